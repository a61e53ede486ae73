"""002's switched environments as the virtual environment of the 1-DOF task
(``study.environments.switched``) and the protocol that crosses guard x request period.

References: the environment's own linear dynamics (its steady state under a constant coupled
velocity, in closed form); 002's results, that naive state-dependent switching goes unstable while
the hybrid-passivity guard keeps it bounded, and that the guard misses switches when requests come
faster than the storage condition allows.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from study.cli import main
from study.environments.switched import SwitchedEnvironment
from study.environments.switched_config import SwitchedEnvironmentConfig
from study.participants.synthetic import DEFAULT_POPULATION, SyntheticParticipant
from study.tasks.wall_reach.loop import simulate
from tests.helpers import REPO

PROTOCOL = REPO / "protocols" / "switching.yaml"


def _config(**kwargs) -> SwitchedEnvironmentConfig:
    return SwitchedEnvironmentConfig(type="switched_environment", **kwargs)


def test_a_steady_push_settles_where_the_environments_dynamics_say() -> None:
    """Constant velocity v into environment A alone (requests never come: a period beyond the
    run). At rest ``x2 = B3 x3`` and ``y = x3 (1 + B3 / B2)``, with the coupled velocity
    ``y = (v - x2 / b*) / (1 + B1 / b*)``, so ``x3 = v / ((1 + B3 / B2)(1 + B1 / b*) + B3 / b*)``;
    the force is ``-(x2 + B1 y)``."""
    cfg = _config(request_period_s=600.0)
    env = SwitchedEnvironment(cfg, 1e-3)
    v = 0.02
    for _ in range(20000):
        f = env.force(0.001, v)
    a, b_star = cfg.a, cfg.coupling_damping
    x3 = v / ((1.0 + a.B3 / a.B2) * (1.0 + a.B1 / b_star) + a.B3 / b_star)
    x2 = a.B3 * x3
    y = (v - x2 / b_star) / (1.0 + a.B1 / b_star)
    assert env.sample_values()["environment_regime_1"] == 0.0
    assert env.sample_values()["environment_velocity_m_s"] == pytest.approx(x3, rel=1e-6)
    assert f == pytest.approx(-(x2 + a.B1 * y), rel=1e-6)


def test_before_the_surface_the_environment_renders_nothing() -> None:
    env = SwitchedEnvironment(_config(position=0.0), 1e-3)
    assert env.force(-0.01, 0.5) == 0.0
    assert env.sample_values()["environment_spring_force_n"] == 0.0


def _trial(**environment):
    from study.tasks.wall_reach.params import TrialParams

    params = TrialParams.model_validate({
        "device": {"model": "one_dof", "mass": 0.075, "damping": 0.5,
                   "encoder_resolution": 3.0e-5, "force_limit": 8.5, "travel": 0.2},
        "controller": {"rate_hz": 1000.0, "velocity_filter_hz": 100.0},
        "environment": {"type": "switched_environment", **environment},
        "task": {"type": "wall_reach", "start": -0.05, "target": 0.01, "hold_s": 2.0,
                 "time_limit_s": 4.0}})
    participant = SyntheticParticipant(
        traits={k: d.mean for k, d in DEFAULT_POPULATION.items() if k != "rating_bias"},
        biases={})
    return simulate(params, participant, np.random.default_rng(5))


def test_naive_switching_vibrates_and_the_guard_keeps_the_contact_quiet() -> None:
    """002's state-dependent rule on the 1-DOF device with the population's mean hand: without
    the guard the contact chatters up to the amplifier's limit; with it the force stays that of
    a quiet push."""
    naive = _trial(guard="none")
    guarded = _trial(guard="passive_hybrid")
    assert naive.measures["peak_force_n"] > 5.0
    assert naive.measures["vibration_rms_n"] > 0.5
    assert guarded.measures["peak_force_n"] < 0.5
    assert guarded.measures["vibration_rms_n"] < 0.05 * naive.measures["vibration_rms_n"]
    assert naive.measures["missed_switches"] == 0.0
    regime = naive.samples["environment_regime_1"]
    assert set(np.unique(regime)) == {0.0, 1.0}


def test_the_guard_lets_switches_through_in_contact_once_the_hand_has_done_the_work() -> None:
    """The storage condition counts the work the handle did on the environment since the
    regime's last activation: pushing into it, switches back to A happen during the contact."""
    run = _trial(guard="passive_hybrid", request_period_s=0.1)
    regime = run.samples["environment_regime_1"]
    in_contact = run.samples["measured_position_m"] >= 0.0
    changes = np.flatnonzero(np.diff(regime) != 0) + 1
    assert np.count_nonzero(in_contact[changes]) >= 5
    assert {0.0, 1.0} <= set(regime[changes])
    assert run.measures["max_switch_delay_s"] > 0.0  # some wait for the condition


def test_requests_every_40_ms_miss_switches_under_the_guard_and_none_without() -> None:
    guarded = _trial(guard="passive_hybrid", request_period_s=0.04)
    naive = _trial(guard="none", request_period_s=0.04)
    assert guarded.measures["missed_switches"] > 0.0
    assert naive.measures["missed_switches"] == 0.0
    assert naive.measures["switches"] == math.floor((naive.duration_s - 1e-9) / 0.04)  # each request


@pytest.mark.parametrize("override, fragment", [
    ("environment.policy=fifo", "environment.policy: Input should be 'queue' or 'skip'"),
    ("environment.a.B1=-20", "environment.a.B1: -20.0 N s/m: the coupled velocity needs B1 > "
                             "-coupling_damping"),
])
def test_bad_switching_gets_one_line_and_exit_2(override, fragment, capsys) -> None:
    assert main(["validate", str(PROTOCOL), "--set", override]) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize("old, new, fragment", [
    ("guarded: passive_hybrid", "guarded: lyapunov", "Input should be 'none' or 'passive_hybrid'"),
    ("every_40ms: 0.04", "every_40ms: 0", "Input should be greater than 0"),
    ("every_40ms: 0.04", "every_40ms: 0.0001", "environment.request_period_s: 0.0001 s is "
                                               "shorter than the controller's period 0.001 s"),
])
def test_bad_factor_levels_get_one_line_and_exit_2(old, new, fragment, write_protocol,
                                                   capsys) -> None:
    text = PROTOCOL.read_text()
    assert old in text
    assert main(["validate", str(write_protocol(text.replace(old, new)))]) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1, err


def test_the_protocol_crosses_guard_and_requests_and_adds_the_environments_columns(capsys) -> None:
    from study.protocol import load_protocol
    from study.run.folder import trial_columns

    assert main(["validate", str(PROTOCOL)]) == 0
    assert "6 conditions x 2 repetitions" in capsys.readouterr().out
    protocol = load_protocol(PROTOCOL)
    columns = trial_columns(protocol)
    assert columns[-4:] == ["switches", "missed_switches", "max_switch_delay_s", "samples"]
    assert [name for name, _ in protocol.state_fields][-3:] == [
        "environment_regime_1", "environment_spring_force_n", "environment_velocity_m_s"]


def test_a_wall_protocol_keeps_its_columns() -> None:
    from study.protocol import load_protocol
    from study.run.folder import trial_columns

    protocol = load_protocol(REPO / "protocols" / "virtual_wall.yaml")
    assert "switches" not in trial_columns(protocol)
    assert protocol.state_fields == protocol.task.state_fields


def test_each_environment_alone_is_passive_as_002_says_and_its_impedance_is_the_continuous_one(
        ) -> None:
    """002: each environment alone gives a passive interaction. Colgate's margin of each
    rendered impedance on the 1-DOF device alone (0.5 N s/m) is positive; and at low frequency
    the sampled impedance is the continuous model's, ``H = Z(jw) jw`` with ``Z = F / v`` of the
    environment behind its coupling."""
    from study.environments.impedances import switched_environment
    from study.stability import passivity_margin

    cfg = _config()
    T = 1e-3
    rendered = switched_environment(cfg, T)
    for label in ("A", "B"):
        assert passivity_margin(0.5, T, rendered[label]) > 0.0, label
    w = 2 * math.pi * 0.2  # well below the environments' resonances (5 Hz for A)
    for label, env in (("A", cfg.a), ("B", cfg.b)):
        c = 1.0 / (1.0 + env.B1 / cfg.coupling_damping)
        a = np.array([[-env.K / env.B2 - env.K * c / cfg.coupling_damping, -env.K],
                      [1.0 / env.M, -env.B3 / env.M]])
        x2_per_v = np.linalg.solve(1j * w * np.eye(2) - a, np.array([env.K * c, 0.0]))[0]
        z_cont = (1.0 - env.B1 * c / cfg.coupling_damping) * x2_per_v + env.B1 * c
        h = rendered[label](np.exp(1j * w * T))
        assert h == pytest.approx(z_cont * 1j * w, rel=5e-3), label


def test_study_plan_predicts_both_regimes(capsys) -> None:
    assert main(["plan", str(PROTOCOL), "--stability"]) == 0
    out = capsys.readouterr().out
    assert "A, device" in out and "B, device" in out  # one column per regime


def test_the_regimes_margins_are_the_readmes() -> None:
    """The README's numbers: Colgate's margin of A and B on the 1-DOF device alone (0.5 N s/m)."""
    from study.environments.impedances import switched_environment
    from study.stability import passivity_margin

    rendered = switched_environment(_config(), 1e-3)
    assert passivity_margin(0.5, 1e-3, rendered["A"]) == pytest.approx(0.36, abs=0.005)
    assert passivity_margin(0.5, 1e-3, rendered["B"]) == pytest.approx(0.32, abs=0.005)


def test_the_guards_decisions_do_not_hang_on_the_last_bits(small_runs, tmp_path):
    """The guard compares a regime's storage with its value at the last activation, sample by
    sample. Started 1 nm further out, the shipped protocol's first participant switches as
    often, misses as many switches and waits as long in every trial as in the session's small
    run: no decision sits on the rounding of that comparison."""
    import pandas as pd

    from study.protocol import load_protocol, make_plan
    from study.run.runner import run_study

    shared = pd.read_csv(small_runs.path("switching") / "trials.csv")
    protocol = load_protocol(PROTOCOL, participants=1, overrides=("task.start=-0.050000001",))
    run_study(protocol, make_plan(protocol), tmp_path / "nudged")
    nudged = pd.read_csv(tmp_path / "nudged" / "trials.csv")
    first = shared[shared.participant == "sub-01"].reset_index(drop=True)
    columns = ["condition", "status", "switches", "missed_switches", "max_switch_delay_s"]
    pd.testing.assert_frame_equal(nudged[columns], first[columns])
    assert (first.missed_switches > 0).any() and (first.switches > 0).any()
