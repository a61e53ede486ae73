"""Tests of 002's switched virtual environments (study.stability.switching).

References: 002's parameters and initial state (Sect. 3, 3.1, 3.2); its results: each
environment alone is stable (Fig. 4a, b), the state-dependent switching between them diverges
(Fig. 4c), the hybrid-passivity guard keeps it bounded (Fig. 5a), and with switch requests
every 0.04 s some are missed while every 0.1 s none is (Fig. 5b, c, policy (b): skip).
"""

from __future__ import annotations

import numpy as np
import pytest

from study.errors import StudyError
from study.stability.switching import (ENVIRONMENT_A, ENVIRONMENT_B, EXAMPLE_002, closed_loop,
                                       regime_storages, simulate_switched_environments)


def test_the_environments_of_002():
    a, b = closed_loop(ENVIRONMENT_A), closed_loop(ENVIRONMENT_B)
    # the environments' own rows are 002's Eq. 6 and 7 (up to the coupled input terms)
    assert a[1, 1:].tolist() == pytest.approx([-1.0 - 20.0 / 12.0 / (1 - 0.11 / 12), -20.0])
    assert a[2].tolist() == pytest.approx([0.0, 50.0, -0.5])
    assert b[2].tolist() == pytest.approx([0.0, 20.0, -1.0])
    # each alone is a stable interaction (Fig. 4a, b)
    assert np.all(np.linalg.eigvals(a).real < 0) and np.all(np.linalg.eigvals(b).real < 0)


def test_naive_switching_diverges_and_the_guard_keeps_it_bounded():
    naive = simulate_switched_environments("none", request_period_s=None, duration_s=3.0)
    guarded = simulate_switched_environments("passive_hybrid", request_period_s=None,
                                             duration_s=3.0)
    assert naive.max_norm > 1e4  # Fig. 4c: from |x0| = 1.41, unbounded growth
    assert guarded.max_norm < 3.0 and np.linalg.norm(guarded.states[-1]) < 1.0  # Fig. 5a
    assert len(guarded.switch_delays_s) > 20 and max(guarded.switch_delays_s) > 0
    assert naive.regime.tolist() != guarded.regime.tolist()


def test_requests_every_40_ms_miss_switches_and_every_100_ms_none():
    fast = simulate_switched_environments("passive_hybrid", "skip", 0.04)
    slow = simulate_switched_environments("passive_hybrid", "skip", 0.1)
    assert fast.missed_switches > 0 and slow.missed_switches == 0  # Fig. 5b, c
    assert fast.max_norm < 3.0 and slow.max_norm < 3.0
    queued = simulate_switched_environments("passive_hybrid", "queue", 0.04)
    assert queued.missed_switches == 0 and len(queued.switch_delays_s) > len(fast.switch_delays_s)
    assert simulate_switched_environments("none", "skip", 0.04).max_norm > 1e4


def test_the_port_storage_is_the_environments_energy_and_the_work_done_on_it():
    """The port reading's supply over a period, ``x' W x`` (Van Loan's block exponential),
    against the environment's power at its port integrated along the exact trajectory by the
    trapezoid rule (2000 steps); its storage against the spring's and mass's energy."""
    from scipy.linalg import expm

    storages, supplies = regime_storages("port")
    T, b_star = EXAMPLE_002["T"], EXAMPLE_002["b_coupling"]
    x0 = np.array([0.3, -0.7, 1.1])
    for env, s, w in zip((ENVIRONMENT_A, ENVIRONMENT_B), storages, supplies):
        assert x0 @ s @ x0 == pytest.approx(x0[1] ** 2 / (2 * env.K) + env.M * x0[2] ** 2 / 2)
        a = closed_loop(env)
        t = np.linspace(0.0, T, 2001)
        x = np.array([expm(a * ti) @ x0 for ti in t])
        y = (x[:, 0] - x[:, 1] / b_star) / (1.0 + env.B1 / b_star)  # the coupled velocity
        power = (x[:, 1] + env.B1 * y) * y                          # the environment's force x y
        assert x0 @ w @ x0 == pytest.approx(np.trapezoid(power, t), rel=1e-6)
    lyapunov_storages, nothing = regime_storages("lyapunov")
    assert not np.any(nothing) and all(np.all(np.linalg.eigvalsh(p) > 0) for p in lyapunov_storages)


def test_only_the_lyapunov_storage_switches_as_002_shows():
    """002 names no storage (its Fig. 5a switches with a delay; 5b misses some of the requests
    every 0.04 s, 5c none of those every 0.1 s). Eq. 10 at the environment's port, whose energy
    is no storage of the non-passive environment, holds back all but one switch of the state rule;
    37 of the 74 requests every 0.04 s (the same count as an independent computation of that
    reading gave) and none every 0.1 s."""
    rule = simulate_switched_environments("passive_hybrid", storage="port")
    assert rule.max_norm < 3.0 and len(rule.switch_delays_s) == 1 and rule.missed_switches == 30
    lyapunov = simulate_switched_environments("passive_hybrid")
    assert lyapunov.missed_switches == 0 and len(lyapunov.switch_delays_s) == 53
    assert simulate_switched_environments("passive_hybrid", "skip", 0.04,
                                          storage="port").missed_switches == 37
    assert simulate_switched_environments("passive_hybrid", "skip", 0.1,
                                          storage="port").missed_switches == 0


@pytest.mark.parametrize("kwargs, fragment", [
    ({"guard": "lyapunov"}, "guard must be"), ({"policy": "fifo"}, "policy must be"),
    ({"request_period_s": 0.0}, "request_period_s"), ({"duration_s": 1e4}, "duration_s"),
    ({"storage": "kyp"}, "storage must be"),
])
def test_bad_input(kwargs, fragment):
    with pytest.raises(StudyError, match=fragment):
        simulate_switched_environments(**kwargs)


def test_the_figure_of_002(tmp_path):
    from study.reports.zwidth_figure import switching_figure

    runs = {"naive": simulate_switched_environments("none", duration_s=1.0),
            "guarded": simulate_switched_environments("passive_hybrid", duration_s=1.0),
            "every 0.04 s": simulate_switched_environments("passive_hybrid", "skip", 0.04, 1.0)}
    path = switching_figure(runs, tmp_path / "switching.png")
    assert path.stat().st_size > 10_000


def test_study_switching_prints_the_runs_and_refuses_an_unknown_policy(tmp_path, capsys) -> None:
    import json

    from study.cli import main

    assert main(["lab", "switching", "--period", "state", "0.04", "--duration", "3", "--json",
                 "--plot", str(tmp_path / "s.png")]) == 0
    runs = json.loads(capsys.readouterr().out)
    assert runs["passive_hybrid, every 0.04 s"]["missed_switches"] == 8  # 002: requests missed
    assert runs["none, state rule"]["max_norm"] > 1e6                   # 002: naive diverges
    assert (tmp_path / "s.png").stat().st_size > 10_000
    assert main(["lab", "switching", "--guard", "passive_hybrid", "--storage", "lyapunov",
                 "port", "--period", "0.04", "--json"]) == 0
    both = json.loads(capsys.readouterr().out)
    assert {k: v["missed_switches"] for k, v in both.items()} == {
        "passive_hybrid (lyapunov), every 0.04 s": 8, "passive_hybrid (port), every 0.04 s": 37}
    assert main(["lab", "switching", "--policy", "fifo"]) == 2
    err = capsys.readouterr().err
    assert "policy must be queue or skip, found 'fifo'" in err and len(err.strip().splitlines()) == 1
    assert main(["lab", "switching", "--period", "soon"]) == 2
    assert "--period 'soon': a period in s or 'state'" in capsys.readouterr().err
