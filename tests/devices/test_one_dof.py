"""Tests of the 1-DOF impedance device (study.devices.one_dof).

Every reference is independent of the code under test: closed-form responses of a mass-damper,
numerical integration of the continuous ODE with scipy.integrate.solve_ivp, the analytic step
response of a first-order low-pass, or plain arithmetic bounds on quantisation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from study.devices.one_dof import OneDofDevice, discretise

RTOL = 1e-9


def _msd_flow(mass: float, damping: float, stiffness: float, x0: float, v0: float, force: float,
              duration: float) -> tuple[float, float]:
    """State of ``m x'' + b x' + k x = u`` after ``duration`` with ``u`` held (solve_ivp)."""
    def rhs(_t, y):
        return [y[1], (force - damping * y[1] - stiffness * y[0]) / mass]

    sol = solve_ivp(rhs, (0.0, duration), [x0, v0], method="DOP853", rtol=1e-13, atol=1e-18)
    assert sol.success
    return float(sol.y[0, -1]), float(sol.y[1, -1])


def _mass_damper_closed_form(mass: float, damping: float, x0: float, v0: float, force: float,
                             t: float) -> tuple[float, float]:
    """Exact response of ``m x'' + b x' = F`` (F held): free decay plus constant-force step."""
    tau = mass / damping
    one_minus_e = -math.expm1(-t / tau)
    x = x0 + v0 * tau * one_minus_e + force / damping * (t - tau * one_minus_e)
    v = v0 * (1.0 - one_minus_e) + force / damping * one_minus_e
    return x, v


MASS_DAMPER_CASES = [
    (0.075, 0.5, 1e-3),     # the shipped device alone at 1 kHz
    (1.575, 10.5, 5e-3),    # device plus a typical hand at 200 Hz
    (2.0, 20.0, 1e-4),      # 10 kHz
    (0.5, 100.0, 1e-2),     # b T / m = 2: far from the small-step regime
]


@pytest.mark.parametrize(("mass", "damping", "period"), MASS_DAMPER_CASES)
def test_discretise_mass_damper_matches_closed_form(mass, damping, period):
    """Reference: the closed-form mass-damper response x(t) = x0 + v0 m/b (1 - exp(-b t/m)),
    v(t) = v0 exp(-b t/m), and the constant-force step response
    x(t) = F/b (t - m/b (1 - exp(-b t/m))), v(t) = F/b (1 - exp(-b t/m))."""
    p = discretise(mass, damping, 0.0, period)
    tau = mass / damping
    e = math.exp(-period / tau)
    assert p.a11 == pytest.approx(1.0, rel=RTOL)
    assert p.a12 == pytest.approx(tau * -math.expm1(-period / tau), rel=RTOL)
    assert abs(p.a21) < 1e-12
    assert p.a22 == pytest.approx(e, rel=RTOL)
    assert p.b1 == pytest.approx((period - tau * -math.expm1(-period / tau)) / damping, rel=1e-8)
    assert p.b2 == pytest.approx(-math.expm1(-period / tau) / damping, rel=RTOL)


def test_discretise_pure_mass_is_double_integrator():
    """Reference: Newton for a free mass, x(T) = x0 + v0 T + u T^2 / (2 m), v(T) = v0 + u T / m."""
    mass, period = 0.3, 2e-3
    p = discretise(mass, 0.0, 0.0, period)
    assert (p.a11, p.a21, p.a22) == pytest.approx((1.0, 0.0, 1.0), rel=RTOL, abs=1e-15)
    assert p.a12 == pytest.approx(period, rel=RTOL)
    assert p.b1 == pytest.approx(period**2 / (2 * mass), rel=RTOL)
    assert p.b2 == pytest.approx(period / mass, rel=RTOL)


MSD_CASES = [
    (1.575, 10.5, 400.0, 1e-3),   # device plus mean hand (underdamped)
    (0.075, 0.5, 2000.0, 1e-3),   # light, stiff, barely damped
    (0.1, 50.0, 100.0, 5e-3),     # overdamped
    (0.2, 0.1, 5e4, 5e-3),        # omega T = 2.5: more than a third of a period per sample
]


@pytest.mark.parametrize(("mass", "damping", "stiffness", "period"), MSD_CASES)
def test_discretise_mass_spring_damper_matches_solve_ivp(mass, damping, stiffness, period):
    """Reference: scipy.integrate.solve_ivp (DOP853, rtol 1e-13) of m x'' + b x' + k x = u over one
    period from unit initial position, unit initial velocity and a unit held force."""
    p = discretise(mass, damping, stiffness, period)
    columns = {
        "position": ((1.0, 0.0, 0.0), (p.a11, p.a21)),
        "velocity": ((0.0, 1.0, 0.0), (p.a12, p.a22)),
        "force": ((0.0, 0.0, 1.0), (p.b1, p.b2)),
    }
    for name, ((x0, v0, u), got) in columns.items():
        ref = np.array(_msd_flow(mass, damping, stiffness, x0, v0, u, period))
        scale = np.max(np.abs(ref))
        assert np.max(np.abs(np.array(got) - ref)) <= RTOL * scale, name


def test_free_handle_many_steps_follow_closed_form(device_config):
    """Reference: the closed-form mass-damper response under a constant motor force at t = N T
    (exact discretisation must compose without drift over many steps)."""
    period = 1e-3
    dev = OneDofDevice(device_config, period, velocity_filter_hz=100.0)
    dev.reset(-0.02)
    dev.v = 0.05
    force, n = 0.3, 400
    for _ in range(n):
        hand = dev.step(force, 0.0, 0.0)
        assert abs(hand) < 1e-9  # no hand attached: the momentum balance leaves nothing for it
    x_ref, v_ref = _mass_damper_closed_form(device_config.mass, device_config.damping, -0.02, 0.05,
                                            force, n * period)
    assert dev.x == pytest.approx(x_ref, rel=RTOL)
    assert dev.v == pytest.approx(v_ref, rel=RTOL)


@settings(max_examples=100, deadline=None)
@given(st.floats(-0.2, 0.2, allow_nan=False))
def test_quantise_rounds_to_nearest_count(device_config, position):
    """Reference: arithmetic of an encoder: the reading is a whole number of counts of
    ``encoder_resolution`` and lies within half a count of the true position."""
    dev = OneDofDevice(device_config, 1e-3, 100.0)
    res = device_config.encoder_resolution
    q = dev.quantise(position)
    counts = q / res
    assert abs(counts - round(counts)) < 1e-6
    assert abs(q - position) <= res / 2 * (1 + 1e-9)


def test_quantise_examples(device_config):
    """Reference: hand-computed readings for positions 0.4, 0.6 and -1.7 counts."""
    dev = OneDofDevice(device_config, 1e-3, 100.0)
    res = device_config.encoder_resolution
    assert dev.quantise(0.4 * res) == 0.0
    assert dev.quantise(0.6 * res) == pytest.approx(res, rel=1e-12)
    assert dev.quantise(-1.7 * res) == pytest.approx(-2 * res, rel=1e-12)


@settings(max_examples=100, deadline=None)
@given(st.floats(-1e4, 1e4, allow_nan=False))
def test_saturate_clips_symmetrically(device_config, force):
    """Reference: numpy.clip to [-force_limit, force_limit]; odd symmetry f(-F) = -f(F)."""
    dev = OneDofDevice(device_config, 1e-3, 100.0)
    limit = device_config.force_limit
    assert dev.saturate(force) == np.clip(force, -limit, limit)
    assert dev.saturate(-force) == -dev.saturate(force)


@pytest.mark.parametrize("cutoff_hz", [20.0, 100.0, 300.0])
def test_velocity_estimate_is_first_order_lowpass_step_response(make_device_config, cutoff_hz):
    """Reference: the analytic step response of a first-order low-pass sampled at t = n T,
    v (1 - exp(-2 pi f_c n T)), for a handle that starts moving at constant speed v at t = 0
    (encoder fine enough that quantisation is below 1e-12 m/s)."""
    cfg = make_device_config(encoder_resolution=1e-15)
    period, speed, x0 = 1e-3, 0.12, -0.05
    dev = OneDofDevice(cfg, period, cutoff_hz)
    dev.reset(x0)
    for n in range(1, 200):
        dev.x = x0 + speed * n * period
        _, v_est = dev.sample()
        expected = speed * -math.expm1(-2 * math.pi * cutoff_hz * n * period)
        assert v_est == pytest.approx(expected, rel=1e-8, abs=1e-10)


@pytest.mark.parametrize("speed", [0.013, 0.1, -0.37])
def test_velocity_estimate_converges_within_one_count_per_period(device_config, speed):
    """Reference: encoder arithmetic. Each backward difference of readings within half a count of
    the truth is within one count per period of the true speed, so after the filter has settled
    (10 time constants) every estimate is too; and over N samples the mean estimate is within
    (3 + 2/alpha) res/(N T) of the true speed (telescoping sums of the differences and of the
    filter update)."""
    period, cutoff_hz, x0 = 1e-3, 100.0, 0.0123
    dev = OneDofDevice(device_config, period, cutoff_hz)
    dev.reset(x0)
    res = device_config.encoder_resolution
    settle = math.ceil(10 / (2 * math.pi * cutoff_hz * period))
    n = 2000
    estimates = []
    for k in range(1, settle + n + 1):
        dev.x = x0 + speed * k * period
        _, v_est = dev.sample()
        if k > settle:
            estimates.append(v_est)
    estimates = np.array(estimates)
    assert np.max(np.abs(estimates - speed)) <= res / period * (1 + 1e-6)
    alpha = 1.0 - math.exp(-2 * math.pi * cutoff_hz * period)
    bound = res / (n * period) * (3.0 + 2.0 / alpha)
    assert abs(estimates.mean() - speed) <= bound


def _hand_force_reference(cfg, hand_mass, hand_damping, hand_stiffness, x0, v0, motor, target,
                          target_velocity, period):
    """Mean hand force over one period and the final state, from solve_ivp of the coupled ODE.

    Device: m a = F_motor + F_hand - b v; hand: F_hand = K_h (x_r - x) + B_h (v_r - v) - m_h a.
    The third state integrates F_hand over the period.
    """
    m, b = cfg.mass, cfg.damping

    def rhs(_t, y):
        x, v, _ = y
        spring_damper = hand_stiffness * (target - x) + hand_damping * (target_velocity - v)
        a = (motor + spring_damper - b * v) / (m + hand_mass)
        return [v, a, spring_damper - hand_mass * a]

    sol = solve_ivp(rhs, (0.0, period), [x0, v0, 0.0], method="DOP853", rtol=1e-13, atol=1e-16)
    assert sol.success
    x, v, impulse = sol.y[:, -1]
    return impulse / period, x, v


HAND_CASES = [
    # hand mass, damping, stiffness, x0, v0, motor, target, target velocity
    (1.5, 10.0, 400.0, -0.01, 0.05, 0.0, 0.02, 0.1),      # hand only, motor off
    (1.0, 5.0, 1000.0, 0.003, -0.2, 0.0, 0.0, 0.0),       # hand only, pulled back to rest
    (2.0, 20.0, 200.0, 0.004, 0.08, -3.0, 0.01, 0.0),     # pushing against a motor force
    (0.0, 0.0, 0.0, 0.0, 0.1, 1.5, 0.0, 0.0),             # no hand: its force must be zero
]


@pytest.mark.parametrize("period", [1e-3, 5e-3])
@pytest.mark.parametrize(("hm", "hb", "hk", "x0", "v0", "motor", "xr", "vr"), HAND_CASES)
def test_step_returns_mean_hand_force(device_config, period, hm, hb, hk, x0, v0, motor, xr, vr):
    """Reference: solve_ivp of device plus hand, integrating the hand's force
    K_h (x_r - x) + B_h (v_r - v) - m_h a over the period (the hand's impulse on the handle)."""
    dev = OneDofDevice(device_config, period, 100.0, hm, hb, hk)
    dev.reset(x0)
    dev.v = v0
    got = dev.step(motor, xr, vr)
    ref_force, ref_x, ref_v = _hand_force_reference(device_config, hm, hb, hk, x0, v0, motor, xr,
                                                    vr, period)
    assert dev.x == pytest.approx(ref_x, rel=RTOL, abs=1e-14)
    assert dev.v == pytest.approx(ref_v, rel=RTOL, abs=1e-12)
    scale = max(abs(ref_force), abs(motor), hk * abs(xr - x0) + hb * abs(vr - v0), 1e-3)
    assert abs(got - ref_force) <= 1e-8 * scale


def test_step_sequence_matches_piecewise_solve_ivp(device_config):
    """Reference: solve_ivp over 50 consecutive periods with the motor force and the hand's
    equilibrium point piecewise constant, as a zero-order hold delivers them."""
    period, hm, hb, hk = 2e-3, 1.5, 10.0, 400.0
    rng = np.random.default_rng(4)
    dev = OneDofDevice(device_config, period, 100.0, hm, hb, hk)
    dev.reset(-0.02)
    x, v = -0.02, 0.0
    for _ in range(50):
        motor, xr, vr = rng.uniform(-2, 2), rng.uniform(-0.03, 0.03), rng.uniform(-0.1, 0.1)
        got = dev.step(motor, xr, vr)
        ref_force, x, v = _hand_force_reference(device_config, hm, hb, hk, x, v, motor, xr, vr,
                                                period)
        assert got == pytest.approx(ref_force, rel=1e-7, abs=1e-9)
    assert dev.x == pytest.approx(x, rel=1e-9)
    assert dev.v == pytest.approx(v, rel=1e-8, abs=1e-12)
