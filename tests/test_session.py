"""Sessions simulate a participant's trials in batches (study.run.session.run_planned_trials and
simulate_trials): the reference is the same trials run one by one with run_planned_trial, each
virtual trial rated against the measures of the real trial just before it, as a session did
before trials were batched."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from study.protocol import load_protocol, make_plan
from study.run import session
from study.run.session import (draw_participant, run_planned_trial, run_planned_trials,
                               simulate_trials)

PROTOCOLS = Path(__file__).resolve().parents[1] / "protocols"


def _one_by_one(protocol, participant, trials):
    """Results of ``trials`` run one after the other, references passed along."""
    questions = list(protocol.questions)
    results, reference = [], None
    for planned in trials:
        result = run_planned_trial(protocol, participant, questions, planned, reference)
        reference = dict(result.measures) if planned.kind == "real" else None
        results.append(result)
    return results


def _assert_same(batched, alone):
    assert len(batched) == len(alone)
    for b, a in zip(batched, alone):
        assert b.status == a.status and b.ratings == a.ratings and b.n_samples == a.n_samples
        for name, value in a.measures.items():
            if math.isnan(value):
                assert math.isnan(b.measures[name]), name
            else:
                assert b.measures[name] == pytest.approx(value, rel=1e-9, abs=1e-12), name
        for name, values in a.samples.items():
            np.testing.assert_allclose(b.samples[name], values, rtol=1e-9, atol=1e-9,
                                       err_msg=name)


@pytest.fixture(scope="module")
def friction():
    protocol = load_protocol(PROTOCOLS / "friction_compensation.yaml", participants=1)
    trials = make_plan(protocol).for_participant(0)[:6]  # real, virtual, real, virtual, ...
    participant = draw_participant(protocol, 0)
    return protocol, participant, trials, _one_by_one(protocol, participant, trials)


def test_non_interference_batched_trials_equal_trials_run_one_by_one(friction):
    protocol, participant, trials, alone = friction
    assert [t.kind for t in trials] == ["real", "virtual"] * 3
    assert len({t.condition.name for t in trials if t.kind == "virtual"}) > 1  # a real batch
    batched = run_planned_trials(protocol, participant, list(protocol.questions), trials, None)
    _assert_same(batched, alone)
    assert all(r.ratings["realism"] is not None for r, t in zip(batched, trials)
               if t.kind == "virtual")


def test_a_chunk_boundary_after_a_real_trial_keeps_its_reference(friction, monkeypatch):
    """Chunks of three trials: the second chunk starts with a virtual trial whose reference is
    the real trial that ended the first chunk."""
    protocol, participant, trials, alone = friction
    monkeypatch.setattr(session, "BATCH_TRIALS", 3)
    pairs = list(simulate_trials(protocol, participant, trials))
    assert [p for p, _ in pairs] == trials
    _assert_same([r for _, r in pairs], alone)


def test_pieces_cover_the_session_and_keep_each_real_trial_with_its_virtual_one():
    """The pieces worker processes simulate (session_pieces): contiguous from the first
    unfinished trial to the last, at most one trial longer than asked, and none but the first
    starting just after a real trial (its virtual trial is rated against it)."""
    protocol = load_protocol(PROTOCOLS / "friction_compensation.yaml", participants=1)
    trials = tuple(make_plan(protocol).for_participant(0))  # real, virtual, real, ...
    assert [t.kind for t in trials[:2]] == ["real", "virtual"]
    for done in (0, 1, 5, len(trials) - 1):
        for size in (1, 2, 3, 7, session.BATCH_TRIALS, 100):
            job = session.SessionJob(protocol, trials, done, 0, Path("."))
            pieces = session.session_pieces(job, size)
            assert pieces[0][0] == done and pieces[-1][1] == len(trials)
            assert all(a[1] == b[0] for a, b in zip(pieces, pieces[1:]))
            assert all(trials[start - 1].kind != "real" for start, _ in pieces[1:])
            assert all(stop - start <= min(size, session.BATCH_TRIALS) + 1
                       for start, stop in pieces)


def test_each_piece_gives_the_results_of_the_session_run_whole(friction):
    """Reference: the trials run one by one (the fixture). The same trials simulated piece by
    piece, as worker processes do, starting after the first real trial (the session's
    reference passed to the first piece only)."""
    protocol, _, trials, alone = friction
    reference = dict(alone[0].measures)
    job = session.SessionJob(protocol, tuple(trials), 1, 0, Path("."), reference=reference)
    pieces = session.session_pieces(job, 2)
    assert len(pieces) >= 2
    results = [r for start, stop in pieces for r in session.simulate_piece(job, start, stop)]
    _assert_same(results, alone[1:])
