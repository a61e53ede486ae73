"""The contract checkers (study.tasks.check, study.control.check, study.participants.check) over
every built-in task, stage and participant model, and on broken records (a checker that cannot
fail checks nothing)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from study.control.registry import REGISTRY as STAGES
from study.control.registry import stage_specs
from study.participants.registry import participant_specs
from study.protocol import load_protocol
from study.contract_check import ContractError
from study.control.check import check_stage
from study.participants.check import check_participant
from study.tasks.check import check_task
from study.tasks.registry import task_specs
from study.participants.population import TraitRange
from study.participants.synthetic import SyntheticParticipant
from study.tasks.result import TrialRecord

PROTOCOLS = Path(__file__).resolve().parents[2] / "protocols"
SHORT = {"wall_reach": "virtual_wall.yaml", "pick_and_place": "friction_compensation.yaml",
         "sphere_contact": "optimal_posture.yaml", "transparency_chirp": "transparency.yaml"}
"""A shipped protocol of each built-in task (every one is here: see the test below)."""
PARTICIPANTS = {"sphere_contact": "device_alone", "transparency_chirp": "passive_grip"}
"""Tasks whose trials another participant model performs."""


def _short_params(task: str):
    """The last condition of the task's shipped protocol, cut short by its ``short_trial``."""
    protocol = load_protocol(PROTOCOLS / SHORT[task],
                             overrides=list(task_specs()[task].short_trial))
    return protocol.trial_params(protocol.conditions[-1])


def test_every_builtin_task_has_a_protocol_here_and_a_short_trial() -> None:
    builtin = {name for name, spec in task_specs().items() if spec.simulate.startswith("study.")}
    assert set(SHORT) == builtin
    assert all(task_specs()[name].short_trial for name in builtin)


@pytest.mark.parametrize("task", sorted(SHORT))
def test_builtin_tasks_keep_the_contract(task) -> None:
    spec = task_specs()[task]
    passed = check_task(spec, params=_short_params(task),
                        participant=PARTICIPANTS.get(task, "synthetic"))
    expected = {"declarations", "short trial", "determinism", "answers"}
    assert expected | ({"stability"} if spec.stability else set()) <= set(passed)


EXAMPLES = {"damper_coupling": {"damping": 20.0},
            "spring_damper_coupling": {"stiffness": 300.0, "damping": 5.0},
            "low_pass": {"cutoff_hz": 50.0}}
"""Configurations of the built-in stages whose fields have no defaults."""


DEVICES = {"optimal_posture": "redundant_7dof"}
"""Stages that need a particular arm (a redundant one)."""


@pytest.mark.parametrize("name", sorted(stage_specs()))
def test_builtin_stages_keep_the_contract(name) -> None:
    spec = stage_specs()[name]
    config = spec.config(**EXAMPLES[name]) if name in EXAMPLES else None
    device = {"device": DEVICES[name]} if name in DEVICES else {}
    assert check_stage(spec, config=config, **device) == ["declarations", "imports", "ticks",
                                                          "determinism"]


class _Remembering:
    """A stage whose reset() forgets nothing: its force grows from run to run."""

    def __init__(self) -> None:
        self.calls = 0

    @classmethod
    def build(cls, configs, context):
        return cls()

    def reset(self) -> None:
        """Keeps its count (the bug the checker must find)."""

    def apply(self, tick) -> None:
        self.calls += 1
        tick.tau += 1e-3 * self.calls


def test_check_stage_finds_broken_records(monkeypatch) -> None:
    spec = stage_specs()["low_pass"]
    wrong = dataclasses.replace(spec, name="smoothing", shaping_fields=("order",),
                                implementation="no_such_module:LowPass")
    with pytest.raises(ContractError) as caught:
        check_stage(wrong)
    message = str(caught.value)
    assert "config has no field stage: Literal['smoothing']" in message
    assert "shaping_fields ['order'] are not fields of its config" in message
    assert "cannot import 'no_such_module'" in message
    remembering = dataclasses.replace(stage_specs()["gravity_compensation"],
                                      implementation="tests.tasks.test_check:_Remembering")
    with pytest.raises(ContractError, match="not the record registered as"):
        check_stage(remembering)
    monkeypatch.setitem(STAGES._records, "gravity_compensation", remembering)
    with pytest.raises(ContractError, match="two runs differ"):
        check_stage(remembering)


class _Restless(SyntheticParticipant):
    """Draws its traits from a generator of its own: not reproducible."""

    @classmethod
    def draw(cls, population, questions, rng):
        return super().draw(population, questions, np.random.default_rng())


class _Cramped(SyntheticParticipant):
    """Declares a range its own default population does not lie in."""

    trait_ranges = {**SyntheticParticipant.trait_ranges, "hand_mass": TraitRange(0.1, 1.0, "kg")}


def test_check_participant_finds_broken_records() -> None:
    spec = participant_specs()[0]
    with pytest.raises(ContractError, match="two draws with one seed differ"):
        check_participant(dataclasses.replace(spec, model=_Restless))
    with pytest.raises(ContractError, match="has no rate_many"):
        check_participant(dataclasses.replace(spec, model=object))
    with pytest.raises(ContractError, match=r"population\['hand_mass'\]: mean 1.5 kg lies outside"):
        check_participant(dataclasses.replace(spec, model=_Cramped))


@pytest.mark.parametrize("spec", participant_specs(), ids=lambda s: f"{s.name}@{s.task}")
def test_builtin_participants_keep_the_contract(spec) -> None:
    assert check_participant(spec) == ["declarations", "draw", "determinism"]


def _noisy(params, participant, rng):  # draws from a generator of its own: not reproducible
    record = task_specs()["wall_reach"].simulator()(params, participant, rng)
    noise = np.random.default_rng().standard_normal()
    return TrialRecord(record.status, record.period_ns, record.samples,
                       {**record.measures, "peak_force_n": noise})


def test_check_task_finds_broken_records() -> None:
    spec = task_specs()["wall_reach"]
    broken = dataclasses.replace(spec, state_fields=(("position", "no unit"),),
                                 measures=("status",), simulate="no_such_module:simulate")
    with pytest.raises(ContractError) as caught:
        check_task(broken)
    message = str(caught.value)
    assert "'position' does not end with a unit" in message
    assert "reserved trials.csv columns ['status']" in message
    assert "cannot import 'no_such_module'" in message
    noisy = dataclasses.replace(spec, simulate="tests.tasks.test_check:_noisy")
    with pytest.raises(ContractError, match="two runs with one seed differ"):
        check_task(noisy, params=_short_params("wall_reach"))


@pytest.mark.parametrize("name", ["transparency", "switching"])
def test_the_new_shipped_protocols_pass_study_check(name, capsys) -> None:
    """The task, participant model, stages and environment of each protocol keep their
    contracts (a short trial of its first condition, twice with one seed)."""
    from study.cli import main
    from tests.helpers import REPO

    assert main(["check", str(REPO / "protocols" / f"{name}.yaml")]) == 0, \
        capsys.readouterr().err  # (the task's short_trial cuts the chirp to 2.5 s)
