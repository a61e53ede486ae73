"""Property test: any edit of a shipped protocol is either refused on one line or runs.

Hypothesis mutates the three shipped protocols (a value replaced by another of any kind, a key
deleted, renamed or added, one to three edits at a time) and asserts that ``study validate``
either accepts the result, and then one planned trial of it simulates and makes a trials.csv row,
or refuses it with exit code 2 and a single ``error:`` line (no traceback). The examples are
derandomised, so every run of the suite tries the same mutations.

Reference: the contract of the command line itself (exit code 2 and one line for bad input).
"""

from __future__ import annotations

import contextlib
import copy
import io
import math
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from study.cli import main
from study.protocol import load_protocol, make_plan
from study.run.session import draw_participant, run_planned_trials, trial_row
from tests.helpers import REPO, examples

FULL = {"virtual_wall": 200, "coupling_variants": 150, "friction_compensation": 150}
"""Mutations tried per shipped protocol in the full Hypothesis profile (about 40 % of them
validate and run a trial)."""
EXAMPLES = {name: examples(n) for name, n in FULL.items()}
"""Mutations tried under the loaded profile: the full profile's, 15 % of them in the fast one
(:func:`tests.helpers.examples`). (The examples are derandomised from the source of the test's
inner function, decorator included: keep it as it is to keep trying the same mutations.)"""

_NUMBERS = [-1e300, -1.0, -1e-9, 0.0, 1e-9, 1e-3, 0.5, 1.0, 2.0, 7.5, 100.0, 1e4, 1e9, 1e300,
            math.inf, -math.inf, math.nan]
VALUES = st.one_of(
    st.sampled_from(_NUMBERS),
    st.floats(min_value=-10.0, max_value=10.0),
    st.integers(min_value=-3, max_value=3),
    st.sampled_from([10**6, 2**64, True, False, None, "", "NA", "1.0", "1e3", "abc", [], {},
                     [1, 2], [0.5, "x"], {"a": 1}]),
    st.text(min_size=1, max_size=4),
)


def _paths(tree: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path in ``tree`` (mapping keys and sequence indices), outermost first."""
    out = []
    items = tree.items() if isinstance(tree, dict) else enumerate(tree) if isinstance(tree, list) else ()
    for key, value in items:
        out.append((*prefix, key))
        out.extend(_paths(value, (*prefix, key)))
    return out


def _parent(tree: Any, path: tuple) -> Any:
    for key in path[:-1]:
        tree = tree[key]
    return tree


@st.composite
def _mutation(draw: st.DrawFn, tree: dict) -> tuple[dict, list[str]]:
    """``tree`` with one to three edits, and their description."""
    tree = copy.deepcopy(tree)
    done = []
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(tree)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent, key = _parent(tree, path), path[-1]
        op = draw(st.sampled_from(["scale", "scale", "scale", "replace", "replace", "delete",
                                   "rename", "add"]))
        value = parent[key]
        if op == "scale" and isinstance(value, (int, float)) and not isinstance(value, bool):
            factor = draw(st.sampled_from([0.0, 0.1, 0.5, 0.9, 1.1, 2.0, 10.0, -1.0]))
            parent[key] = type(value)(value * factor) if isinstance(value, float) else value * int(
                factor if factor == int(factor) else 2)
        elif op == "scale":
            continue
        elif op == "replace":
            parent[key] = draw(VALUES)
        elif op == "delete":
            del parent[key]
        elif op == "rename" and isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=6))] = parent.pop(key)
        elif op == "add" and isinstance(parent, dict):
            parent[draw(st.sampled_from(["colour", "speed", "extra", "model", "type"]))] = draw(VALUES)
        else:
            continue
        done.append(f"{op} {'.'.join(map(str, path))}")
    return tree, done


def _validate(file: Path) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["validate", str(file)])
    return code, err.getvalue()


def _run_one_trial(file: Path) -> None:
    """The first planned trial of the first participant (with its real reference trial when the
    task compares with one), as a session simulates and records it."""
    protocol = load_protocol(file)
    plan = make_plan(protocol)
    first = plan.trials[0].participant
    trials = [t for t in plan.trials if t.participant == first]
    trials = trials[:2] if trials[0].kind == "real" else trials[:1]
    participant = draw_participant(protocol, 0)
    for planned, result in zip(trials, run_planned_trials(protocol, participant,
                                                          list(protocol.questions), trials, None)):
        row = trial_row(protocol, planned, result)
        assert row["status"] == result.status and isinstance(result.status, str)


@pytest.mark.parametrize("name", FULL)
def test_a_mutated_protocol_is_refused_on_one_line_or_runs(name, tmp_path_factory):
    source = REPO / "protocols" / f"{name}.yaml"
    tree = yaml.safe_load(source.read_text(encoding="utf-8"))
    folder = tmp_path_factory.mktemp(name)
    outcomes = {"valid": 0, "refused": 0}

    @settings(max_examples=EXAMPLES[name], deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(_mutation(tree))
    def check(mutated: tuple[dict, list[str]]) -> None:
        data, edits = mutated
        file = folder / f"{name}.yaml"
        file.write_text(yaml.safe_dump(data, sort_keys=False, allow_unicode=True),
                        encoding="utf-8")
        code, err = _validate(file)
        assert "Traceback" not in err, (edits, err)
        if code == 0:
            outcomes["valid"] += 1
            _run_one_trial(file)
        else:
            outcomes["refused"] += 1
            errors = [line for line in err.splitlines() if not line.startswith("warning: ")]
            assert code == 2, (edits, err)
            assert len(errors) == 1 and errors[0].startswith("error: "), (edits, err)

    check()
    # both branches were exercised (a mutation generator that only ever breaks the protocol, or
    # never does, would test one side only): at least 20 valid and 40 refused of the full
    # profile's examples, as many in proportion of the fast profile's
    share = EXAMPLES[name] / FULL[name]
    assert (outcomes["valid"] >= 20 * share and outcomes["refused"] >= 40 * share), outcomes
