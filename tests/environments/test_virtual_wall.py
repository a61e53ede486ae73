"""Tests of the virtual wall and its virtual coupling (study.environments.virtual_wall).

References: the wall law of Eq. 1 of the stability paper (F = -(K d + B d'), pushing only), plane
geometry for the penetration, springs in series for the coupled steady state, the analytic
exponential relaxation of a spring-and-dampers chain, and the force balance of a massless proxy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from study.participants.minimum_jerk import minimum_jerk
from study.environments.virtual_wall import VirtualWall
from study.environments.virtual_wall_config import CouplingConfig, VirtualWallConfig

PERIOD = 1e-3


def _wall(stiffness, damping, position=0.0, coupling=None, period=PERIOD) -> VirtualWall:
    cfg = VirtualWallConfig(type="virtual_wall", position=position, stiffness=stiffness,
                            damping=damping, coupling=coupling)
    return VirtualWall(cfg, period)


@settings(max_examples=300, deadline=None)
@given(wall_x=st.floats(-0.1, 0.1), offset=st.floats(-0.3, 0.3))
def test_penetration_is_distance_past_the_surface(wall_x, offset):
    """Reference: plane geometry, d = max(x - x_wall, 0) for a wall facing negative x (pymunk's
    signed distance must reproduce it for depths well inside the box)."""
    wall = _wall(1000.0, 0.0, position=wall_x)
    x = wall_x + offset
    assert wall.penetration(x) == pytest.approx(max(x - wall_x, 0.0), abs=1e-12)


@settings(max_examples=300, deadline=None)
@given(stiffness=st.floats(0.0, 1e4), damping=st.floats(0.0, 50.0),
       offset=st.floats(1e-9, 0.05) | st.floats(-0.05, -1e-9) | st.just(0.0),
       velocity=st.floats(-1.0, 1.0))
def test_direct_wall_force_is_eq1_pushing_only(stiffness, damping, offset, velocity):
    """Reference: Eq. 1 of the stability paper, F = -(K d + B v) while the handle is inside the
    wall, 0 outside, and clipped to 0 where Eq. 1 would pull the handle into the wall."""
    wall = _wall(stiffness, damping, position=0.02)
    x = 0.02 + offset
    got = wall.force(x, velocity)
    depth = max(x - 0.02, 0.0)
    eq1 = -(stiffness * depth + damping * velocity) if depth > 0.0 else 0.0
    expected = min(eq1, 0.0)
    assert got == pytest.approx(expected, rel=1e-9, abs=1e-9)
    assert got <= 0.0


def test_direct_wall_zero_outside_for_any_velocity():
    """Reference: Eq. 1 applies only to a penetration; outside the wall no force, whatever the
    speed of approach."""
    wall = _wall(2000.0, 10.0)
    for x in (-0.1, -1e-3, -1e-9, 0.0):
        for v in (-2.0, 0.0, 2.0):
            assert wall.force(x, v) == 0.0


SERIES_CASES = [
    # K, B, K_c, B_c
    (1000.0, 0.0, 2000.0, 5.0),
    (2000.0, 5.0, 3000.0, 0.0),
    (500.0, 2.0, 5000.0, 10.0),
    (3000.0, 0.0, 1000.0, 0.0),
]


@pytest.mark.parametrize(("k", "b", "kc", "bc"), SERIES_CASES)
@pytest.mark.parametrize("depth", [1e-3, 4e-3])
def test_coupled_wall_steady_state_is_springs_in_series(k, b, kc, bc, depth):
    """Reference: springs in series. A handle held still at depth d feels K K_c / (K + K_c) d at
    steady state, and the proxy rests at x_wall + K_c / (K + K_c) d (the spring deflections split
    in inverse proportion to the stiffnesses)."""
    wall_x = 0.01
    wall = _wall(k, b, position=wall_x, coupling=CouplingConfig(stiffness=kc, damping=bc))
    x = wall_x + depth
    wall.reset(x)
    for _ in range(3000):  # >> (B + B_c) / (K + K_c) = 5 ms at most here
        force = wall.force(x, 0.0)
    assert force == pytest.approx(-k * kc / (k + kc) * depth, rel=1e-9)
    assert wall.proxy_m == pytest.approx(wall_x + kc / (k + kc) * depth, rel=1e-9)


@pytest.mark.parametrize(("k", "b", "bc"), [(1000.0, 0.0, 5.0), (2000.0, 3.0, 10.0),
                                            (500.0, 1.0, 2.0)])
def test_pure_damper_coupling_relaxes_exponentially(k, b, bc):
    """Reference: the analytic exponential. With K_c = 0 and the handle held still at depth d0,
    the massless proxy obeys (B_c + B) x_p' = -K (x_p - x_wall), so x_p - x_wall = d0 exp(-t/tau)
    with tau = (B_c + B)/K and the handle force is B_c x_p' = -B_c d0/tau exp(-t/tau). Each
    sampled force must lie between the analytic force at the start and at the end of its period,
    and successive samples must shrink exactly by exp(-T/tau)."""
    wall_x, d0 = 0.0, 4e-3
    tau = (bc + b) / k
    wall = _wall(k, b, position=wall_x, coupling=CouplingConfig(stiffness=0.0, damping=bc))
    x = wall_x + d0
    wall.reset(x)
    n = int(5 * tau / PERIOD)
    forces = np.array([wall.force(x, 0.0) for _ in range(n)])
    t = np.arange(n) * PERIOD

    def analytic(time):
        return -bc * d0 / tau * np.exp(-time / tau)

    assert np.all(forces < 0.0)
    mags = np.abs(forces)
    assert np.all(mags <= np.abs(analytic(t)) * (1 + 1e-9))
    assert np.all(mags >= np.abs(analytic(t + PERIOD)) * (1 - 1e-9))
    np.testing.assert_allclose(forces[1:] / forces[:-1], math.exp(-PERIOD / tau), rtol=1e-9)
    slope = np.polyfit(t, np.log(mags), 1)[0]
    assert -1.0 / slope == pytest.approx(tau, rel=1e-9)


def _approach_hold_withdraw(period):
    """Minimum-jerk approach 8 mm into a wall at 0, a hold, then a minimum-jerk withdrawal."""
    t_move = np.arange(0.0, 0.3, period)
    x_in, v_in = minimum_jerk(t_move, -0.01, 0.008, 0.3)
    x_hold = np.full(300, 0.008)
    x_out, v_out = minimum_jerk(t_move, 0.008, -0.01, 0.3)
    return (np.concatenate([x_in, x_hold, x_out]),
            np.concatenate([v_in, np.zeros(300), v_out]))


NEVER_PULL_CASES = [
    pytest.param(None, id="direct wall"),
    pytest.param((2000.0, 0.0), id="spring coupling"),
    pytest.param((2000.0, 5.0), id="spring-damper coupling"),
    pytest.param((0.0, 5.0), id="pure damper coupling"),
]


@pytest.mark.parametrize("coupling", NEVER_PULL_CASES)
def test_wall_without_wall_damping_never_pulls(coupling):
    """Reference: force balance of the massless proxy (module docstring). The coupling transmits
    exactly the wall's force on the proxy, K d_p + B d_p'; with B = 0 that is K d_p >= 0 in
    contact and 0 in free space, so the handle is never pulled toward the wall, whatever it does
    (here: a smooth approach 8 mm into the wall, a hold, a smooth withdrawal)."""
    cc = None if coupling is None else CouplingConfig(stiffness=coupling[0], damping=coupling[1])
    wall = _wall(1000.0, 0.0, coupling=cc)
    xs, vs = _approach_hold_withdraw(PERIOD)
    wall.reset(xs[0])
    forces = np.array([wall.force(x, v) for x, v in zip(xs, vs)])
    # the wall did push while the handle was inside (a pure damper only about B_c v: it relaxes)
    assert np.min(forces) < (-0.2 if coupling == (0.0, 5.0) else -1.0)
    assert np.max(forces) <= 1e-9


def test_spring_coupling_releases_a_handle_that_leaves_the_wall():
    """Reference: force balance of a massless proxy behind a one-sided wall. With a spring-only
    coupling the proxy sits on the handle as soon as the handle is outside the wall (no force
    can hold it anywhere else), so a handle pulled 1 mm out of the wall feels no force; the
    two-sided reading of the wall spring gives +K K_c/(K + K_c) * 1 mm instead."""
    wall = _wall(1000.0, 0.0, coupling=CouplingConfig(stiffness=2000.0, damping=0.0))
    wall.reset(3e-3)
    for _ in range(10):
        wall.force(3e-3, 0.0)  # settled in contact
    assert wall.force(-1e-3, 0.0) == pytest.approx(0.0, abs=1e-9)


def test_pure_damper_coupling_does_not_pull_on_withdrawal():
    """Reference: force balance of a massless proxy joined by a damper only, B_c (v - v_p) = 0 in
    free space: once the relaxed proxy has left the wall it moves with the handle and carries no
    force, so withdrawing a handle (still 5 mm deep) at 0.1 m/s never pulls it inward."""
    wall = _wall(1000.0, 0.0, coupling=CouplingConfig(stiffness=0.0, damping=5.0))
    x = 5e-3
    wall.reset(x)
    for _ in range(200):
        wall.force(x, 0.0)  # the pure damper lets the wall relax: proxy back at the surface
    forces = []
    for _ in range(20):
        x -= 0.1 * PERIOD
        forces.append(wall.force(x, -0.1))
    assert max(forces) <= 1e-9


FREE_SPACE_CASES = [
    pytest.param(2000.0, 0.0, id="spring coupling"),
    pytest.param(0.0, 5.0, id="pure damper coupling"),
    pytest.param(2000.0, 5.0, id="spring-damper coupling"),
]


@pytest.mark.parametrize(("kc", "bc"), FREE_SPACE_CASES)
def test_coupled_wall_free_space_force_is_zero(kc, bc):
    """Reference: force balance of a massless proxy in free space, K_c (x - x_p) + B_c (x' - x_p')
    = 0: the coupling carries no force while the handle moves at constant speed 5 cm away from
    the wall (measured velocity consistent with the positions)."""
    wall = _wall(1000.0, 0.0, position=0.0, coupling=CouplingConfig(stiffness=kc, damping=bc))
    x0, speed = -0.08, 0.1
    wall.reset(x0)
    forces = [wall.force(x0 + speed * k * PERIOD, speed) for k in range(1, 300)]
    assert np.max(np.abs(forces)) <= 1e-9
