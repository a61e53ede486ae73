"""Plans: blocks, counterbalancing, randomisation and seeds of whole protocols."""

from __future__ import annotations

from collections import Counter


from study.protocol import load_protocol, make_plan, plan_csv
from tests.helpers import TINY_PROTOCOL


def _plan(write_protocol, text=TINY_PROTOCOL, **kw):
    return make_plan(load_protocol(write_protocol(text), **kw))


def test_every_participant_runs_every_condition_per_repetition(write_protocol):
    plan = _plan(write_protocol)
    assert len(plan.trials) == 3 * 4 * 2
    for p in range(3):
        trials = plan.for_participant(p)
        assert [t.trial for t in trials] == list(range(1, 9))
        for block in (1, 2):
            names = [t.condition.name for t in trials if t.block == block]
            assert sorted(names) == sorted(["soft-direct", "soft-coupled", "hard-direct", "hard-coupled"])
            assert {t.repetition for t in trials if t.block == block} == {block}


def test_orders_differ_between_participants_and_seeds(write_protocol):
    plan = _plan(write_protocol, participants=6)
    orders = {tuple(t.condition.name for t in plan.for_participant(p)) for p in range(6)}
    assert len(orders) > 1
    other = _plan(write_protocol, participants=6, seed=8)
    assert plan_csv(plan) != plan_csv(other)


def test_adding_participants_keeps_earlier_ones(write_protocol):
    """Seeds are spawned per participant: participant 1's plan does not depend on the count."""
    small = _plan(write_protocol, participants=2)
    big = _plan(write_protocol, participants=5)
    assert small.trials == big.trials[: len(small.trials)]


def test_sequential_keeps_table_order(write_protocol):
    plan = _plan(write_protocol, TINY_PROTOCOL.replace("shuffle_within_repetition", "sequential"))
    names = [t.condition.name for t in plan.for_participant(0)]
    assert names == ["soft-direct", "soft-coupled", "hard-direct", "hard-coupled"] * 2


def test_latin_square_of_conditions_with_warning(write_protocol):
    text = TINY_PROTOCOL.replace("  within_participant: shuffle_within_repetition",
                                 "  within_participant: sequential\n  counterbalance: latin_square")
    plan = _plan(write_protocol, text)
    firsts = [plan.for_participant(p)[0].condition.name for p in range(3)]
    assert firsts == ["soft-direct", "soft-coupled", "hard-direct"]
    assert plan.warnings and "3 participants do not fill the 4 orders" in plan.warnings[0]
    assert not _plan(write_protocol, text, participants=8).warnings


def test_blocked_factor_with_williams_blocks(write_protocol):
    text = TINY_PROTOCOL.replace(
        "order:\n", "blocks: {by: coupling}\norder:\n").replace(
        "  within_participant: shuffle_within_repetition",
        "  within_participant: shuffle_within_repetition\n  counterbalance: williams\n  max_run: {wall: 1}")
    plan = _plan(write_protocol, text, participants=4)
    for p in range(4):
        trials = plan.for_participant(p)
        blocks = [[t for t in trials if t.block == b] for b in (1, 2)]
        assert all(len({t.condition.level("coupling") for t in b}) == 1 for b in blocks)
        first = blocks[0][0].condition.level("coupling")
        assert first == ("direct" if p % 2 == 0 else "coupled")  # AB / BA
        walls = [t.condition.level("wall") for t in trials]
        assert all(a != b for a, b in zip(walls, walls[1:]))
        # each repetition of a block holds each condition once
        for b in blocks:
            assert Counter((t.condition.name, t.repetition) for t in b).most_common(1)[0][1] == 1


def test_shuffle_all_mixes_repetitions(write_protocol):
    plan = _plan(write_protocol, TINY_PROTOCOL.replace("shuffle_within_repetition", "shuffle_all"),
                 participants=10)
    assert {t.block for t in plan.trials} == {1}
    mixed = any(
        [t.repetition for t in plan.for_participant(p)] != [1, 1, 1, 1, 2, 2, 2, 2] for p in range(10))
    assert mixed


def test_explicit_conditions_table(write_protocol):
    text = TINY_PROTOCOL.replace("conditions: full_factorial", """conditions:
  - {name: C1, levels: {wall: soft, coupling: direct}}
  - {name: C2, levels: {wall: hard, coupling: direct}}
  - {name: C3, levels: {wall: soft, coupling: coupled}}
  - {name: C4, levels: {wall: hard, coupling: coupled}}""")
    plan = _plan(write_protocol, text)
    assert sorted({t.condition.name for t in plan.trials}) == ["C1", "C2", "C3", "C4"]


def test_plan_csv_columns(write_protocol):
    text = plan_csv(_plan(write_protocol))
    header, first = text.splitlines()[:2]
    assert header == "participant,session,block,trial,repetition,condition,wall,coupling,seed"
    assert first.startswith("sub-01,1,1,1,1,")
