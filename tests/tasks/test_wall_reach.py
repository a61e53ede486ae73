"""Tests of one closed-loop wall-reach trial (study.tasks.wall_reach).

References: the rendered wall law (felt stiffness should be the wall's K, or the series stiffness
K K_c / (K + K_c) behind a virtual coupling), Newton's law on the handle, Colgate's passivity
bound (stability paper, Eq. 3: stable if b > K T / 2 + |B|), and sample counting for time limits.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from study.control.sampling import ControllerConfig
from study.environments.virtual_wall_config import CouplingConfig, VirtualWallConfig
from study.participants.contract import Question
from study.participants.synthetic import DEFAULT_POPULATION, SyntheticParticipant
from study.tasks.wall_reach.fields import STATE_FIELDS
from study.tasks.wall_reach.loop import simulate
from study.tasks.wall_reach.params import TrialParams, WallReachTask
from tests.helpers import simulate_rated

QUESTIONS = [Question("hardness", (1, 7), "felt_stiffness"),
             Question("smoothness", (1, 7), "smoothness")]

MEAN_TRAITS = {name: dist.mean for name, dist in DEFAULT_POPULATION.items()
               if name != "rating_bias"}


def _participant(**traits) -> SyntheticParticipant:
    """The population-mean participant, with trait overrides and no response bias."""
    return SyntheticParticipant(traits={**MEAN_TRAITS, **traits},
                                biases={q.name: 0.0 for q in QUESTIONS})


def _rated_trial(params, participant, questions, rng):
    """One trial simulated, then answered with the same generator (as a session does)."""
    return simulate_rated(simulate, params, participant, questions, rng)


def _params(device, stiffness, damping=0.0, coupling=None, rate_hz=1000.0, **task) -> TrialParams:
    return TrialParams(
        device=device,
        controller=ControllerConfig(rate_hz=rate_hz),
        environment=VirtualWallConfig(type="virtual_wall", stiffness=stiffness, damping=damping,
                                      coupling=coupling),
        task=WallReachTask(type="wall_reach", **task),
    )


@pytest.mark.parametrize("stiffness", [500.0, 1000.0, 2000.0])
def test_direct_wall_felt_stiffness_is_wall_stiffness(device_config, stiffness):
    """Reference: the rendered wall law F = K d (Eq. 1 with B = 0). The felt stiffness of a
    population-mean participant's trial is within 10 % of K. (The shortfall, 6-10 % here, is the
    device's own inertia in the hand force during the impact; see the next test.)"""
    result = _rated_trial(_params(device_config, stiffness), _participant(), QUESTIONS,
                       np.random.default_rng(0))
    assert result.status == "ok"
    assert result.measures["felt_stiffness_n_per_m"] == pytest.approx(stiffness, rel=0.10)


@pytest.mark.parametrize("stiffness", [500.0, 2000.0])
def test_hand_force_obeys_newton_on_the_handle(device_config, stiffness):
    """Reference: Newton's law on the device mass. The recorded hand force is the momentum the
    handle gained that the motor and the device damping do not explain,
    F_hand = m (v[k+1] - v[k]) / T + b (x[k+1] - x[k]) / T - F_motor[k]; and once the inertial
    part m a is taken out, regressing it on penetration and velocity recovers the wall's K to 1 %.
    """
    result = _rated_trial(_params(device_config, stiffness), _participant(), QUESTIONS,
                       np.random.default_rng(0))
    s, period = result.samples, result.period_ns * 1e-9
    m, b = device_config.mass, device_config.damping
    dv, dx = np.diff(s["velocity_m_s"]), np.diff(s["position_m"])
    balance = m * dv / period + b * dx / period - s["motor_force_n"][:-1]
    np.testing.assert_allclose(s["hand_force_n"][:-1], balance, rtol=1e-7, atol=1e-9)

    contact = s["penetration_m"][:-1] > 5e-4
    design = np.column_stack([s["penetration_m"][:-1][contact], s["velocity_m_s"][:-1][contact],
                              np.ones(np.count_nonzero(contact))])
    static = s["hand_force_n"][:-1][contact] - m * dv[contact] / period
    k_fit = np.linalg.lstsq(design, static, rcond=None)[0][0]
    assert k_fit == pytest.approx(stiffness, rel=0.01)


def test_felt_stiffness_light_hand(device_config):
    """Reference: the rendered wall law F = K d. A participant at the population's smallest hand
    mass (1 kg) touching a 500 N/m wall should also feel it within 10 % of K."""
    result = _rated_trial(_params(device_config, 500.0), _participant(hand_mass=1.0), QUESTIONS,
                       np.random.default_rng(0))
    assert result.status == "ok"
    assert result.measures["felt_stiffness_n_per_m"] == pytest.approx(500.0, rel=0.10)


@pytest.mark.parametrize("stiffness", [500.0, 1000.0, 2000.0])
def test_coupled_wall_felt_stiffness_is_series_stiffness(device_config, stiffness):
    """Reference: springs in series. Behind a virtual coupling (K_c = 5000 N/m, B_c = 10 N s/m)
    the felt stiffness is within 10 % of K K_c / (K + K_c), not of K."""
    kc = 5000.0
    params = _params(device_config, stiffness, coupling=CouplingConfig(stiffness=kc, damping=10.0))
    result = _rated_trial(params, _participant(), QUESTIONS, np.random.default_rng(0))
    assert result.status == "ok"
    series = stiffness * kc / (stiffness + kc)
    assert result.measures["felt_stiffness_n_per_m"] == pytest.approx(series, rel=0.10)


def test_trial_is_deterministic_for_a_seed(device_config):
    """Reference: a second run with a fresh generator of the same seed (identical arrays,
    features and ratings); a generator of another seed gives a different reach."""
    params = _params(device_config, 1000.0, coupling=CouplingConfig(stiffness=3000.0, damping=5.0))
    participant = _participant()
    first = _rated_trial(params, participant, QUESTIONS, np.random.default_rng(11))
    again = _rated_trial(params, participant, QUESTIONS, np.random.default_rng(11))
    other = _rated_trial(params, participant, QUESTIONS, np.random.default_rng(12))
    assert set(first.samples) == {name for name, _ in STATE_FIELDS}
    for name in first.samples:
        np.testing.assert_array_equal(first.samples[name], again.samples[name])
    assert first.measures == again.measures
    assert first.ratings == again.ratings
    assert first.measures["movement_time_s"] == again.measures["movement_time_s"]
    assert other.measures["movement_time_s"] != first.measures["movement_time_s"]
    n = min(first.n_samples, other.n_samples)
    assert not np.array_equal(first.samples["hand_target_m"][:n], other.samples["hand_target_m"][:n])
    assert not np.array_equal(first.samples["position_m"][:n], other.samples["position_m"][:n])


# Colgate's bound, Eq. 3: stable for any passive hand if b > K T / 2 + |B|. The hand's damping acts
# in parallel with the device's, so b is their sum. At 200 Hz with the shipped device (b = 0.5
# N s/m) and a hand without damping the bound allows K < 2 b / T = 200 N/m. A light grip (0.2 kg)
# lets an unstable loop grow fast, and an amplifier of 1 kN keeps saturation (which turns the
# divergence into a bounded buzz and is outside the linear theory) out of the way.
COLGATE_RATE_HZ = 200.0
COLGATE_SEEDS = [0, 1, 2]


def _colgate_margin(device, stiffness, hand_damping, wall_damping=0.0):
    """b - (K T / 2 + |B|) of Eq. 3, with b the device's plus the hand's damping."""
    return (device.damping + hand_damping
            - (stiffness / COLGATE_RATE_HZ / 2.0 + abs(wall_damping)))


@pytest.mark.parametrize(("stiffness", "hand_damping", "expected"), [
    pytest.param(20000.0, 0.0, "unstable", id="K 100x the bound"),
    pytest.param(100.0, 0.0, "ok", id="K half the bound"),
    pytest.param(20000.0, 100.0, "ok", id="same K, hand damping 2x K T/2"),
])
@pytest.mark.parametrize("seed", COLGATE_SEEDS)
def test_colgate_passivity_bound(make_device_config, stiffness, hand_damping, expected, seed):
    """Reference: Colgate's passivity bound (stability paper, Eq. 3). Well above it the
    sampled wall injects energy faster than the (hardly damped) hand and device dissipate it and
    the loop diverges: status ``unstable``, no ratings, the recording stopped early. Well below
    it, by a lower K or by more damping, the trial completes with ratings."""
    device = make_device_config(force_limit=1000.0)
    margin = _colgate_margin(device, stiffness, hand_damping)
    assert (margin < 0) == (expected == "unstable")
    assert abs(margin) >= 0.25 * (device.damping + hand_damping)  # clear of the boundary
    params = _params(device, stiffness, rate_hz=COLGATE_RATE_HZ)
    participant = _participant(hand_damping=hand_damping, hand_mass=0.2)
    result = _rated_trial(params, participant, QUESTIONS, np.random.default_rng(seed))
    assert result.status == expected
    planned = round((result.measures["movement_time_s"] + params.task.hold_s) * COLGATE_RATE_HZ)
    if expected == "unstable":
        assert result.ratings == {q.name: None for q in QUESTIONS}
        assert result.n_samples < planned
        x = result.samples["position_m"]
        assert np.max(np.abs(x - params.task.start)) > 0.05  # it really was running away
    else:
        assert all(isinstance(r, int) and 1 <= r <= 7 for r in result.ratings.values())
        assert result.n_samples == planned


def test_time_limit_status(device_config):
    """Reference: sample counting. With time_limit_s = 0.5 s, shorter than any reach (>= 0.4 s
    for this participant's 0.7 s mean with 5 % noise) plus the 1 s hold, the trial stops at
    round(0.5 s / T) samples with status ``time_limit`` (ratings are still given)."""
    params = _params(device_config, 1000.0, time_limit_s=0.5)
    result = _rated_trial(params, _participant(), QUESTIONS, np.random.default_rng(5))
    assert result.measures["movement_time_s"] + params.task.hold_s > params.task.time_limit_s
    assert result.status == "time_limit"
    assert result.n_samples == round(0.5 * 1000.0)
    assert math.isclose(result.duration_s, 0.5, rel_tol=1e-12)
    assert all(isinstance(r, int) for r in result.ratings.values())
