"""The tasks a protocol can run, and everything the platform needs to know about each.

A protocol names its task with ``task.type``. The task decides which parameters a trial has
(its validated parameter model: device, controller, environment, task sections), what is
recorded per controller sample, which summary measures a trial reports, which features a
question can ask about, which participant model performs it and with which population, and
how one trial is simulated. The protocol loader, the session runner and the digital twin only
go through this record, so a new task plugs in here and nowhere else.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel

from study.participants import carrier
from study.participants.population import TraitDistribution
from study.participants.synthetic import (DEFAULT_POPULATION, FEATURES, SyntheticParticipant,
                                          rate_many)
from study.sim import friction_task
from study.sim.trial import MEASURES, STATE_FIELDS, TrialParams, run_trial

__all__ = ["TaskSpec", "TASKS", "task_spec"]


@dataclass(frozen=True)
class TaskSpec:
    """What the platform knows about one task."""

    name: str
    """The ``task.type`` of a protocol."""
    params: type[BaseModel]
    """Model of a trial's parameters (sections device, controller, environment, task)."""
    device_types: tuple[str, ...]
    """Device model ``type`` values the task runs on."""
    state_topic: str
    """Recording topic of the per-sample state."""
    state_title: str
    """Schema title of that topic."""
    state_fields: tuple[tuple[str, str], ...]
    """(name, description with unit) of each per-sample field."""
    measures: tuple[str, ...]
    """Summary measures of a trial, in ``trials.csv`` order."""
    features: tuple[str, ...]
    """What a question may ask about (``trial.questions.*.feature``)."""
    population: Mapping[str, TraitDistribution]
    """Default population of the participant model (a protocol overrides traits)."""
    participant: type
    """Participant model: ``draw(population, questions, rng)``, ``traits``, ``biases``."""
    run: Callable[..., Any]
    """``run(params, participant, questions, rng) -> TrialResult``."""
    rate_many: Callable[..., Any]
    """``rate_many(question, measures, traits, bias, rng)``: answers for many trials at once
    from their measures (the digital twin redraws answers with it)."""
    run_batch: Callable[..., Any] | None = None
    """``run_batch(params_list, participant, questions, rngs, references) -> [TrialResult]``:
    many virtual trials of one participant at once, each with the result ``run`` gives it (the
    task steps them in lockstep, sharing the interpreter's cost); None: trials run one by one."""
    reference_trials: bool = False
    """Whether the task has reference trials with the real object (``trial.reference: real``):
    ``run(..., kind="real")`` simulates one, and ``run(..., reference=measures)`` rates a
    trial against the measures of the reference trial before it."""


TASKS: dict[str, TaskSpec] = {
    "wall_reach": TaskSpec(
        name="wall_reach",
        params=TrialParams,
        device_types=("impedance_1dof",),
        state_topic="/device/state",
        state_title="study.DeviceState",
        state_fields=STATE_FIELDS,
        measures=MEASURES,
        features=FEATURES,
        population=DEFAULT_POPULATION,
        participant=SyntheticParticipant,
        run=run_trial,
        rate_many=rate_many,
    ),
    "pick_and_place": TaskSpec(
        name="pick_and_place",
        params=friction_task.FrictionTrialParams,
        device_types=("arm",),
        state_topic="/arm/state",
        state_title="study.ArmState",
        state_fields=friction_task.FRICTION_STATE_FIELDS,
        measures=friction_task.FRICTION_MEASURES,
        features=carrier.CARRIER_FEATURES,
        population=carrier.DEFAULT_CARRIER_POPULATION,
        participant=carrier.CarrierParticipant,
        run=friction_task.run_pick_place,
        rate_many=carrier.rate_many,
        run_batch=friction_task.run_pick_place_batch,
        reference_trials=True,
    ),
}
"""Registered tasks by name."""


def task_spec(name: str) -> TaskSpec:
    """The task called ``name``.

    Raises
    ------
    KeyError
        With the registered names, if there is none of that name.
    """
    try:
        return TASKS[name]
    except KeyError:
        raise KeyError(f"unknown task {name!r} (tasks: {', '.join(TASKS)})") from None
