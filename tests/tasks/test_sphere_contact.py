"""Tests of the sphere-contact task and the optimal-posture study (003, Sect. 4 and Fig. 12).

References: the linearised Z-width of study.devices.redundancy, with the arm's actuators (a
command one period late, 1 kHz amplifiers; regions (a) and (b) at B = 0: the fixed posture's
exact limit is 297 N/m, the optimal's 2994 N/m), which the full, non-linear collisions run
through ``study run`` must agree with at 200 and 1600 N/m: below the exact limit a collision
settles or keeps a limit cycle at the encoders' quantisation (marginal), above it it is unstable;
003's statement that the optimal posture raises the stable stiffness in regions (a) and (b) and
hardly in (c), where the optimal posture is the home one.
"""

from __future__ import annotations

import csv
import math

import pytest

from study.cli import main
from study.run.folder import load_trials
from tests.helpers import REPO


@pytest.mark.long
def test_the_optimal_posture_study_runs_and_writes_zwidth_csv(small_runs, tmp_path, capsys):
    """On the session's small run of the protocol: stiffness levels 200 and 1600 N/m."""
    out = small_runs.copy("optimal_posture", tmp_path / "run")  # the report writes into it
    assert main(["report", str(out)]) == 0
    rows = list(csv.DictReader((out / "zwidth.csv").open()))
    K = {(r["region"], r["posture"], float(r["B"])): (float(r["K_max"] or "nan"), r["K_marginal"])
         for r in rows}
    assert len(rows) == 12 and set(K) == {(g, p, b) for g in "abc" for p in ("optimal", "fixed")
                                         for b in (0.0, 1.0)}
    trials = load_trials(out).set_index(["region", "posture", "K", "B"])
    for region in "ab":
        # B = 0: 200 N/m settles with either posture; 1600 N/m, 5 times the fixed posture's exact
        # limit (297 N/m), is unstable with it, and below the optimal's (2994 N/m) it settles
        assert K[(region, "fixed", 0.0)] == (200.0, "")
        assert trials.loc[(region, "fixed", "K1600", "B0"), "unstable_contact"] == 1
        assert K[(region, "optimal", 0.0)] == (1600.0, "")
        assert trials.loc[(region, "optimal", "K1600", "B0"), "unstable_contact"] == 0
    # (c): the optimal posture is home there, so both postures are one and give one result
    assert K[("c", "fixed", 0.0)] == K[("c", "optimal", 0.0)]
    assert K[("c", "fixed", 1.0)] == K[("c", "optimal", 1.0)]
    assert (out / "figures" / "zwidth.png").stat().st_size > 10_000
    assert "Z-width K_max" in capsys.readouterr().out


def test_the_protocol_validates_and_its_trials_are_the_grid(capsys):
    assert main(["validate", str(REPO / "protocols" / "optimal_posture.yaml")]) == 0
    assert "96 conditions" in capsys.readouterr().out


README_ZWIDTH = {  # (region, posture, B): (K_max, K_marginal), N/m: the README's table (0: none)
    ("a", "fixed", 0.0): (200.0, ()), ("a", "optimal", 0.0): (1600.0, (1200, 2400)),
    ("b", "fixed", 0.0): (200.0, ()), ("b", "optimal", 0.0): (1600.0, (1200, 2400)),
    ("c", "fixed", 0.0): (600.0, (800,)), ("c", "optimal", 0.0): (600.0, (800,)),
    ("a", "fixed", 1.0): (200.0, (400, 600, 800)),
    ("a", "optimal", 1.0): (1600.0, (1200, 2400, 3200)),
    ("b", "fixed", 1.0): (200.0, (400, 600, 800)),
    ("b", "optimal", 1.0): (1600.0, (1200, 2400, 3200)),
    ("c", "fixed", 1.0): (1600.0, (1200,)), ("c", "optimal", 1.0): (1600.0, (1200,)),
}


def _nudged(params, metres: float):
    """The trial with its contact point moved along the sphere's surface by ``metres``."""
    azimuth, elevation = params.task.contact
    radius = params.environment.radius
    task = params.task.model_copy(
        update={"contact": (azimuth + metres / (radius * math.cos(elevation)), elevation)})
    return params.model_copy(update={"task": task})


def _verdict(record) -> str:
    return ("unstable" if record.measures["unstable_contact"] else
            "marginal" if record.measures["marginal_contact"] else "stable")


@pytest.mark.reproduction
@pytest.mark.xdist_group("shipped_runs")
def test_the_shipped_grid_gives_the_readme_table_and_survives_a_nanometre(shipped_runs):
    """The whole grid of ``protocols/optimal_posture.yaml`` through ``study run`` and ``study
    report``: the README's table (pinned here: simulated values); no collision below the exact
    limit of its linearised loop is unstable (the independent reference, study posture's); and
    the verdicts do not hang on the last bits: every collision started 1 nm along the surface
    gets the same verdict, or one next to it (marginal where it was stable or unstable, or the
    reverse), never stable where it was unstable or the reverse (the
    same held for starts moved by 1, 2, 3, 5 and 10 nm either way when the criterion was set, on
    ideal actuators: one collision of the 96 turned from stable to marginal; with the arm's
    actuators, the 1 nm move turns the fixed posture's 400 N/m at B = 1 N s/m from marginal to
    stable, in (a) and in its mirror image (b))."""
    import numpy as np

    from study.devices.arm import ArmDevice
    from study.devices.redundancy import REGIONS, compare_postures
    from study.protocol import load_protocol
    from study.tasks.sphere_contact.loop import simulate_batch

    shipped = REPO / "protocols" / "optimal_posture.yaml"
    out = shipped_runs.folder("optimal_posture")
    assert main(["report", str(out)]) == 0
    rows = list(csv.DictReader((out / "zwidth.csv").open()))
    table = {(r["region"], r["posture"], float(r["B"])):
             (float(r["K_max"] or 0.0), tuple(int(float(k)) for k in r["K_marginal"].split()))
             for r in rows}
    assert table == README_ZWIDTH

    protocol = load_protocol(shipped)
    params = [protocol.trial_params(c) for c in protocol.conditions]
    arm = ArmDevice(params[0].device, None)
    B = sorted({p.environment.damping for p in params})
    limits = {(r["region"], r["posture"], r["B"]): r["boundary"]
              for r in compare_postures(arm, np.array([100.0]), np.array(B))}
    trials = load_trials(out)
    for c, p in zip(protocol.conditions, params):
        region = next(k for k, v in REGIONS.items() if tuple(v) == tuple(p.task.contact))
        levels = dict(c.levels)
        limit = limits[(region, levels["posture"], p.environment.damping)]
        row = trials[trials["condition"] == c.name].iloc[0]
        if p.environment.stiffness < limit:
            assert row["unstable_contact"] == 0, (c.name, limit)

    verdicts = {row.condition: "unstable" if row.unstable_contact else
                "marginal" if row.marginal_contact else "stable" for row in trials.itertuples()}
    moved = [_nudged(p, 1e-9) for p in params]
    nudged = simulate_batch(moved, None, [None] * len(moved), [None] * len(moved))
    changed = []
    for i, record in enumerate(nudged):
        name = protocol.conditions[i].name
        # a verdict may move into or out of marginal, never between stable and unstable
        assert {_verdict(record), verdicts[name]} != {"stable", "unstable"}, (name, verdicts[name])
        changed += [name] if _verdict(record) != verdicts[name] else []
    # almost every verdict is the same; (a) and (b) are mirror images, so a change comes twice
    assert len(changed) <= 2, changed
