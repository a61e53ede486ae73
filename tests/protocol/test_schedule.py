"""Counterbalancing designs and the run-length search."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from study.protocol.schedule import (NoOrderError, latin_square, order_with_max_run,
                                     participant_label, trial_seed, williams_design)


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6, 7])
def test_latin_square_is_latin(n):
    rows = latin_square(n)
    assert all(sorted(r) == list(range(n)) for r in rows)
    assert all(sorted(col) == list(range(n)) for col in zip(*rows))


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6, 7, 8])
def test_williams_balances_first_order_carry_over(n):
    """Williams (1949): every ordered pair of distinct conditions is adjacent equally often."""
    rows = williams_design(n)
    assert len(rows) == (n if n % 2 == 0 else 2 * n)
    assert all(sorted(r) == list(range(n)) for r in rows)
    assert all(sorted(col) == sorted(list(range(n)) * (len(rows) // n)) for col in zip(*rows))
    pairs = {}
    for r in rows:
        for a, b in zip(r, r[1:]):
            pairs[(a, b)] = pairs.get((a, b), 0) + 1
    expected = len(rows) * (n - 1) // (n * (n - 1))
    assert set(pairs) == set(itertools.permutations(range(n), 2))
    assert set(pairs.values()) == {expected}


def test_williams_even_four_matches_textbook():
    """The standard 4-condition Williams square (first row A B D C)."""
    assert williams_design(4) == [[0, 1, 3, 2], [1, 2, 0, 3], [2, 3, 1, 0], [3, 0, 2, 1]]


def _max_run(seq, level_of):
    best = run = 1
    for a, b in zip(seq, seq[1:]):
        run = run + 1 if level_of[a] == level_of[b] else 1
        best = max(best, run)
    return best


@settings(max_examples=60, deadline=None)
@given(n_levels=st.integers(2, 4), per_level=st.integers(1, 3), reps=st.integers(1, 3),
       k=st.integers(1, 3), seed=st.integers(0, 2**32 - 1), blocked=st.booleans())
def test_search_keeps_items_and_limits(n_levels, per_level, reps, k, seed, blocked):
    """Every found order is a permutation of each block and keeps runs within k."""
    conditions = list(range(n_levels * per_level))
    level_of = np.array([c // per_level for c in conditions])
    blocks = [conditions[:] for _ in range(reps)] if blocked else [conditions * reps]
    try:
        out = order_with_max_run(blocks, [(k, level_of)], np.random.default_rng(seed))
    except NoOrderError:
        # Only possible when a level must repeat more than k times in a row somewhere.
        assert per_level > k * (n_levels - 1) + k or blocked
        return
    assert [sorted(b) for b in out] == [sorted(b) for b in blocks]
    assert _max_run([i for b in out for i in b], level_of) <= k


def test_search_proves_infeasibility():
    """Three items of level 0 and one of level 1 cannot avoid two 0s in a row."""
    level_of = np.array([0, 0, 0, 1])
    with pytest.raises(NoOrderError) as e:
        order_with_max_run([[0, 1, 2, 3]], [(1, level_of)], np.random.default_rng(0))
    assert e.value.exhausted


def test_search_respects_block_boundaries():
    """The run-length limit spans block boundaries."""
    level_of = np.array([0, 1])
    out = order_with_max_run([[0, 1], [0, 1], [0, 1]], [(1, level_of)], np.random.default_rng(3))
    flat = [i for b in out for i in b]
    assert _max_run(flat, level_of) == 1
    assert flat in ([0, 1] * 3, [1, 0] * 3)


def test_search_is_bounded():
    """Eight items of level 0 and six of level 1 cannot alternate; proving it takes more than
    the budget, so the search stops without having proved it."""
    level_of = np.arange(12) % 2
    with pytest.raises(NoOrderError) as e:
        order_with_max_run([list(range(12)) + [0, 2]], [(1, level_of)], np.random.default_rng(0),
                           budget=50)
    assert not e.value.exhausted and e.value.visited > 50


def test_a_feasible_order_is_found_when_the_random_search_runs_out():
    """Reference: an order exists (four levels of nine items each, no level twice in a row:
    cycle through the levels). The random search with this seed runs out of budget; the second
    search, crowded levels first, finds one."""
    conditions = list(range(12))
    level_of = np.array([c // 3 for c in conditions])
    out = order_with_max_run([conditions * 3], [(1, level_of)], np.random.default_rng(4))
    assert sorted(out[0]) == sorted(conditions * 3)
    assert _max_run(out[0], level_of) == 1


def test_same_generator_same_order():
    level_of = np.array([0, 0, 1, 1, 2, 2])
    a = order_with_max_run([list(range(6)) * 2], [(1, level_of)], np.random.default_rng(11))
    b = order_with_max_run([list(range(6)) * 2], [(1, level_of)], np.random.default_rng(11))
    c = order_with_max_run([list(range(6)) * 2], [(1, level_of)], np.random.default_rng(12))
    assert a == b and a != c


def test_labels_and_seeds():
    assert participant_label(0, 12) == "sub-01"
    assert participant_label(99, 120) == "sub-100"
    assert trial_seed(1, 0, 1) != trial_seed(1, 0, 2) != trial_seed(1, 1, 1)
    assert trial_seed(1, 0, 1) == trial_seed(1, 0, 1)
