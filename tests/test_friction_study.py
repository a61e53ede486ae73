"""The shipped friction study end to end: 004's protocol, its ANOVA design and its report."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from study.protocol import load_protocol, make_plan
from study.run.runner import run_study

PROTOCOLS = Path(__file__).resolve().parents[1] / "protocols"


def test_protocol_reproduces_table_1():
    """004 Table 1: 8 conditions, mu_i in {0, 3} kg/s, each twice, a real trial before each."""
    protocol = load_protocol(PROTOCOLS / "friction_compensation.yaml")
    mus = [tuple(protocol.trial_params(c).controller.chain[1].mu) for c in protocol.conditions]
    assert [c.name for c in protocol.conditions] == [f"C{i}" for i in range(1, 9)]
    assert mus == [(0, 0, 0), (3, 0, 0), (0, 3, 0), (0, 0, 3), (3, 3, 0), (3, 0, 3), (0, 3, 3), (3, 3, 3)]
    plan = make_plan(protocol)
    assert protocol.spec.participants.count == 10 and len(plan.trials) == 10 * 16 * 2
    orders = {tuple(t.condition.name for t in plan.for_participant(p) if t.kind == "virtual")
              for p in range(10)}
    assert len(orders) == 10  # every participant gets an own order


def _report_and_analysis(folder, participants: int, capsys) -> None:
    """``study report --json`` and ``study analyze --json`` on a friction run of
    ``participants``: Tables 2 and 3 beside the paper's, the seven effects per item, the files."""
    from study.cli import main

    capsys.readouterr()
    assert main(["report", str(folder), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    rows = {(r["dv"], r["effect"]): r for r in report["table3"]["rows"]}
    df = {(1, participants - 1)}
    assert len(rows) == 14 and {(r["df1"], r["df2"]) for r in rows.values()} == df
    assert (rows[("realism", "mu2")]["paper_F"], rows[("realism", "mu2")]["paper_p"]) == (5.25, 0.048)
    assert all(r["F"] is not None for r in rows.values())
    table2 = {(r["component"], r["axis"]): r for r in report["table2"]["rows"]}
    assert len(table2) == 9 and all(r["simulated"] is not None and r["paper"] for r in table2.values())
    assert main(["analyze", str(folder), "--json"]) == 0
    results = json.loads(capsys.readouterr().out)
    assert [r["dv"] for r in results] == ["realism", "perceived_load"]
    for result in results:
        assert len(result["effects"]) == 7
        assert {(e["df1"], e["df2"]) for e in result["effects"]} == df
    for name in ("report.md", "figure8.png", "figure9.png"):
        assert (folder / name).stat().st_size > 0


@pytest.mark.long
def test_the_friction_report_and_analysis_on_a_small_run(small_runs, tmp_path, capsys):
    run = small_runs.copy("friction_compensation", tmp_path / "run")  # the report writes into it
    trials = pd.read_csv(run / "trials.csv")
    assert (trials.kind == "real").sum() == (trials.kind == "virtual").sum() == 3 * 16
    _report_and_analysis(run, 3, capsys)


@pytest.mark.reproduction
@pytest.mark.xdist_group("shipped_runs")
def test_friction_study_runs_with_the_papers_design(shipped_runs, capsys):
    """The whole protocol, 10 participants and 320 trials: none goes unstable at the default
    parameters, and its report and analysis have the paper's degrees of freedom."""
    out = shipped_runs.folder("friction_compensation")
    trials = pd.read_csv(out / "trials.csv")
    assert set(trials.status) == {"ok"}  # no trial goes unstable at the default parameters
    assert (trials.kind == "real").sum() == (trials.kind == "virtual").sum() == 160
    _report_and_analysis(out, 10, capsys)

def test_the_compensation_mapping_is_a_factor(tmp_path):
    """Reference: the protocol's factor paths: a factor on controller.chain[1].space binds the
    mapping of mu, level by level, beside the mu factors."""
    text = (PROTOCOLS / "friction_compensation.yaml").read_text()
    text = text.replace("factors:\n", 'factors:\n  mapping: {path: "controller.chain[1].space", '
                        "levels: {axis: joint_at_handle, world: cartesian}}\n")
    head, rest = text.split("conditions:", 1)
    text = (head + "conditions:\n"
            '  - {name: C8-axis, levels: {mapping: axis, mu1: "on", mu2: "on", mu3: "on"}}\n'
            '  - {name: C8-world, levels: {mapping: world, mu1: "on", mu2: "on", mu3: "on"}}\n'
            + rest[rest.index("repetitions:"):]).replace("within: [mu1, mu2, mu3]",
                                                         "within: [mapping]")
    path = tmp_path / "mapping.yaml"
    path.write_text(text)
    protocol = load_protocol(path)
    stages = {c.name: protocol.trial_params(c).controller.chain[1] for c in protocol.conditions}
    assert {name: (s.space, tuple(s.mu)) for name, s in stages.items()} == {
        "C8-axis": ("joint_at_handle", (3.0, 3.0, 3.0)),
        "C8-world": ("cartesian", (3.0, 3.0, 3.0))}


def test_questions_without_reference_trials_are_refused(tmp_path):
    from study.errors import ProtocolError

    path = tmp_path / "p.yaml"
    path.write_text((PROTOCOLS / "friction_compensation.yaml").read_text().replace(
        "  reference: real\n", ""))
    with pytest.raises(ProtocolError, match="trial: task pick_and_place answers its questions by "
                                            "comparing each trial with a real one"):
        load_protocol(path)


def test_power_of_the_friction_study_from_its_digital_twin(small_runs):
    """Reference: a run of the same protocol (the session's small run: its first two
    participants are the pool's, the smallest pool a twin takes). The twin's pool holds the
    run's virtual trials, each with the comparison features against the real trial before it,
    and the power of the paper's design follows from them for both items and all seven
    effects."""
    from study.run.twin import simulate_pool, twin_power

    protocol = load_protocol(PROTOCOLS / "friction_compensation.yaml", participants=2)
    trials = pd.read_csv(small_runs.path("friction_compensation") / "trials.csv")
    virtual = trials[trials.kind == "virtual"]
    pool = simulate_pool(protocol, 2)
    for i, label in enumerate(["sub-01", "sub-02"]):
        mine = virtual[virtual.participant == label]
        for name in ("effort_ratio", "profile_mismatch", "effort_n"):
            assert list(pool.measures[name][i]) == pytest.approx(list(mine[name]), rel=1e-12)
    power = twin_power(pool, [10], 100)
    assert list(power) == ["realism", "perceived_load"]
    for result in power.values():
        assert len(result.effects) == 7
        assert all(0.0 <= r.power <= 1.0 for r in result.records)


def test_interrupted_friction_run_resumes_identically(small_runs, tmp_path):
    """Reference: the same participant's rows of an uninterrupted run (the session's small run:
    a plan keeps its earlier participants when more are added). A session simulates its trials
    in batches; a run stopped after its fifth row (a real trial, within the first batch) and
    resumed writes the same trials.csv, byte for byte: a trial's result does not depend on the
    batch it ran in."""
    protocol = load_protocol(PROTOCOLS / "friction_compensation.yaml", participants=1)
    plan = make_plan(protocol)

    def stop_after_five(done, total):
        if done == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(protocol, plan, tmp_path / "cut", progress=stop_after_five)
    run_study(protocol, plan, tmp_path / "cut", resume=True)
    whole = (small_runs.path("friction_compensation") / "trials.csv").read_text().splitlines()
    first = [whole[0]] + [line for line in whole[1:] if line.startswith("sub-01,")]
    assert (tmp_path / "cut" / "trials.csv").read_text().splitlines() == first


def test_placed_does_not_hang_on_the_last_bits(small_runs):
    """Every trial of the session's small run (virtual and real) that ends placed rests well
    inside the verdict's bounds: its object within half the target's tolerance of the end
    target, within half the lift threshold of the table, slower than half the speed limit (read
    from its recording: position at the last sample, speed over the last period). So rounding
    cannot turn one into 'not placed' (measured: within 0.1 of the tolerance)."""
    from study.recording import read_topics

    run = small_runs.path("friction_compensation")
    protocol = load_protocol(run / "protocol.yaml")
    env = protocol.trial_params(protocol.conditions[0]).environment
    trials = pd.read_csv(run / "trials.csv")
    assert trials.placed.all()
    for path in sorted(run.glob("sub-*/*.mcap")):
        state = read_topics(path)[protocol.task.state_topic]
        for _, samples in state.groupby("trial"):
            x, y = samples.object_x_m.to_numpy(), samples.object_y_m.to_numpy()
            period = float(np.diff(samples.t.to_numpy()[-2:])[0])
            assert abs(x[-1] - env.end) < 0.5 * env.target_tolerance
            assert abs(y[-1] - env.rest_height) < 0.5 * env.lift_threshold
            assert math.hypot(x[-1] - x[-2], y[-1] - y[-2]) / period < 0.5 * env.placed_speed
