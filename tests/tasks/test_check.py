"""The contract checkers (study.tasks.check, study.control.check, study.participants.check) over
every built-in task, stage and participant model, and on broken records (a checker that cannot
fail checks nothing)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from study.control.registry import stage_specs
from study.participants.registry import participant_specs
from study.protocol import load_protocol
from study.contract_check import ContractError
from study.control.check import check_stage
from study.participants.check import check_participant
from study.tasks.check import check_task
from study.tasks.registry import task_specs
from study.tasks.result import TrialRecord

PROTOCOLS = Path(__file__).resolve().parents[2] / "protocols"
SHORT = {"wall_reach": ("virtual_wall.yaml", ["task.hold_s=0.1"]),
         "pick_and_place": ("friction_compensation.yaml",
                            ["task.hold_s=0.1", "task.movement_time_range_s=[0.8, 0.8]"])}


def _short_params(task: str):
    name, overrides = SHORT[task]
    protocol = load_protocol(PROTOCOLS / name, overrides=overrides)
    return protocol.trial_params(protocol.conditions[-1])


@pytest.mark.parametrize("task", sorted(SHORT))
def test_builtin_tasks_keep_the_contract(task) -> None:
    passed = check_task(task_specs()[task], params=_short_params(task))
    assert {"declarations", "short trial", "determinism", "answers"} <= set(passed)


@pytest.mark.parametrize("name", sorted(stage_specs()))
def test_builtin_stages_keep_the_contract(name) -> None:
    assert {"declarations", "imports"} <= set(check_stage(stage_specs()[name]))


@pytest.mark.parametrize("spec", participant_specs(), ids=lambda s: f"{s.name}@{s.task}")
def test_builtin_participants_keep_the_contract(spec) -> None:
    assert check_participant(spec) == ["declarations", "draw", "determinism"]


def _noisy(params, participant, rng):  # draws from a generator of its own: not reproducible
    record = task_specs()["wall_reach"].simulator()(params, participant, rng)
    noise = np.random.default_rng().standard_normal()
    return TrialRecord(record.status, record.period_ns, record.samples,
                       {**record.measures, "peak_force_n": noise})


def test_check_task_finds_broken_records(monkeypatch) -> None:
    spec = task_specs()["wall_reach"]
    broken = dataclasses.replace(spec, state_fields=(("position", "no unit"),),
                                 measures=("status",), simulate="no_such_module:simulate")
    with pytest.raises(ContractError) as caught:
        check_task(broken)
    message = str(caught.value)
    assert "'position' does not end with a unit" in message
    assert "reserved trials.csv columns ['status']" in message
    assert "cannot import 'no_such_module'" in message
    monkeypatch.setattr("tests.tasks.test_check._noisy", _noisy)
    noisy = dataclasses.replace(spec, simulate="tests.tasks.test_check:_noisy")
    with pytest.raises(ContractError, match="two runs with one seed differ"):
        check_task(noisy, params=_short_params("wall_reach"))
