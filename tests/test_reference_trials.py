"""Reference trials with the real object (trial.reference: real), through the core.

The wall task has no real-object trials of its own, so these tests register it for the duration
of a test as a task that has them: its "real" trials are simulated like any other, unrated, and
every virtual trial records which reference measures it was rated against.
"""

from __future__ import annotations

import dataclasses

import pandas as pd
import pytest

from study.protocol import load_protocol, make_plan
from study.run.analysis import analyze_run
from study.run.runner import run_study
from study.tasks import registry
from study.tasks.registry import task_spec
from study.tasks.wall_reach.loop import simulate
from tests.helpers import TINY_PROTOCOL

REFERENCE_PROTOCOL = TINY_PROTOCOL.replace("  questions:", "  reference: real\n  questions:")

_REFERENCES: list = []
"""The references the virtual trials of :func:`simulate_with_references` got, in order."""


def simulate_with_references(params, participant, rng, *, kind="virtual", reference=None):
    """The wall task's simulate as a task with reference trials: a "real" trial is simulated
    like any other (the session gives it no answers), and each virtual trial's reference is
    noted."""
    record = simulate(params, participant, rng)
    if kind != "real":
        _REFERENCES.append(reference)
    return record


@pytest.fixture
def seen(monkeypatch):
    """Register the wall task with reference trials; returns the references the virtual
    trials were rated against, in the order they ran."""
    _REFERENCES.clear()
    spec = dataclasses.replace(task_spec("wall_reach"), reference_trials=True,
                               simulate=f"{__name__}:simulate_with_references")
    # the registry's own table (task_spec and the protocol loader read it)
    monkeypatch.setitem(registry.REGISTRY._records, "wall_reach", spec)
    yield _REFERENCES
    _REFERENCES.clear()


def test_wall_task_refuses_reference_trials(write_protocol):
    from study.errors import ProtocolError

    with pytest.raises(ProtocolError, match="trial.reference: task wall_reach has no reference trials"):
        load_protocol(write_protocol(REFERENCE_PROTOCOL))


def test_plan_puts_a_real_trial_before_each_virtual_one(seen, write_protocol):
    plan = make_plan(load_protocol(write_protocol(REFERENCE_PROTOCOL)))
    trials = plan.for_participant(0)
    assert [t.kind for t in trials] == ["real", "virtual"] * 8
    assert [t.trial for t in trials] == list(range(1, 17))
    assert all(a.condition == b.condition and a.repetition == b.repetition
               for a, b in zip(trials[::2], trials[1::2]))


def test_run_rows_and_references(seen, write_protocol, tmp_path):
    protocol = load_protocol(write_protocol(REFERENCE_PROTOCOL), participants=2)
    run_study(protocol, make_plan(protocol), tmp_path / "run")
    rows = pd.read_csv(tmp_path / "run" / "trials.csv", keep_default_na=False)
    assert list(rows.columns[:8]) == ["participant", "session", "block", "trial", "repetition",
                                      "condition", "kind", "wall"]
    real = rows[rows.kind == "real"]
    assert len(real) == 16 and set(real.condition) == {"real"}
    assert set(real.wall) == {""} and set(real.coupling) == {""} and set(real.stiffness) == {""}
    virtual = rows[rows.kind == "virtual"]
    assert (virtual.stiffness != "").all()
    # each virtual trial was rated against the measures of the real trial just before it
    assert len(seen) == 16 and all(r is not None for r in seen)
    assert [r["felt_stiffness_n_per_m"] for r in seen] == list(real.felt_stiffness_n_per_m.astype(float))
    results = analyze_run(tmp_path / "run")
    assert [(e.df1, e.df2) for e in results[0].effects] == [(1, 1)] * 3


def test_interrupted_after_a_real_trial_resumes_identically(seen, write_protocol, tmp_path):
    protocol = load_protocol(write_protocol(REFERENCE_PROTOCOL), participants=2)
    plan = make_plan(protocol)
    run_study(protocol, plan, tmp_path / "whole")
    whole = list(seen)
    seen.clear()

    def stop_after_five(done, total):
        if done == 5:  # trial 5 is a real one
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(protocol, plan, tmp_path / "cut", progress=stop_after_five)
    seen.clear()  # the interrupted session may have simulated more trials than it wrote
    run_study(protocol, plan, tmp_path / "cut", resume=True)
    assert (tmp_path / "cut" / "trials.csv").read_bytes() == (tmp_path / "whole" / "trials.csv").read_bytes()
    # every virtual trial after the cut (trials 6, 8, ... of participant 1, then participant 2)
    # was rated against the same reference as in the whole run, trial 6 too
    assert seen == whole[2:]


def test_twin_pairs_each_virtual_trial_with_its_real_one(seen, write_protocol, tmp_path):
    """Reference: a run of the same protocol. The pool keeps only the virtual trials, their
    physics equal to the run's virtual rows, each simulated after (and rated against) the same
    real trial as in the run."""
    from study.run.twin import simulate_pool, twin_power

    protocol = load_protocol(write_protocol(REFERENCE_PROTOCOL), participants=2)
    run_study(protocol, make_plan(protocol), tmp_path / "run")
    in_run = list(seen)
    seen.clear()
    pool = simulate_pool(protocol, 2)
    assert seen == in_run
    rows = pd.read_csv(tmp_path / "run" / "trials.csv")
    virtual = rows[rows.kind == "virtual"]
    assert pool.measures["felt_stiffness_n_per_m"].shape == (2, 8)
    for i, label in enumerate(["sub-01", "sub-02"]):
        mine = virtual[virtual.participant == label]
        assert list(pool.measures["felt_stiffness_n_per_m"][i]) == list(
            mine.felt_stiffness_n_per_m)
    power = twin_power(pool, [4], 20)
    assert set(power) == set(protocol.spec.analysis.dvs)


def test_a_run_resumed_after_a_real_trial_on_two_workers_equals_the_whole_run(tmp_path,
                                                                             monkeypatch):
    """Reference: the uninterrupted run in one process. The run stopped after a real trial and
    resumed with two worker processes simulates the session in pieces (of two or three trials
    here): the first rated against the real trial recorded before the stop, the others each
    starting with a real trial."""
    import yaml

    from study.run import session
    from tests.helpers import REPO

    data = yaml.safe_load((REPO / "protocols" / "friction_compensation.yaml").read_text())
    data["task"].update({"hold_s": 0.1, "movement_time_range_s": [0.8, 0.8]})
    data["factors"] = {"mu1": data["factors"]["mu1"]}
    data.pop("conditions", None)
    data["analysis"]["within"] = ["mu1"]
    path = tmp_path / "friction_cut.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    protocol = load_protocol(path, participants=1)
    plan = make_plan(protocol)
    assert [t.kind for t in plan.trials][:2] == ["real", "virtual"] and len(plan.trials) >= 6
    run_study(protocol, plan, tmp_path / "whole")

    def stop_after_the_first(done, total):
        if done == 1:  # a real trial
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(protocol, plan, tmp_path / "cut", progress=stop_after_the_first)
    monkeypatch.setattr(session, "BATCH_TRIALS", 2)  # the runner's pieces (the workers batch
    # as they always do: a trial's result does not depend on its batch)
    job = session.SessionJob(protocol, tuple(plan.trials), 1, 0, tmp_path)
    assert len(session.session_pieces(job)) >= 2
    summary = run_study(protocol, plan, tmp_path / "cut", resume=True, jobs=2)
    assert summary.already_done == 1
    cut, whole = tmp_path / "cut", tmp_path / "whole"
    assert (cut / "trials.csv").read_bytes() == (whole / "trials.csv").read_bytes()
    for recording in sorted(whole.glob("sub-*/*.mcap")):
        assert (cut / recording.relative_to(whole)).read_bytes() == recording.read_bytes()
