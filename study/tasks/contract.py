"""The contract of a task: what the platform needs to know about it, and how it simulates.

A protocol names its task with ``task.type``. The task decides which parameters a trial has (its
validated parameter model: the device, controller, environment and task sections), which device
kinds it runs on, what is recorded per controller sample, which summary measures a trial reports
and how one trial is simulated. It does not answer questions: the participant model does, from
the measures the task returns (:mod:`study.participants`). The protocol loader, the session and
the digital twin only go through a :class:`TaskSpec` from the registry
(:mod:`study.tasks.registry`), so a task plugs in there and nowhere else.

A task's simulation is named by import strings and imported only when a trial runs, so that
validating or planning a protocol never loads the physics stack.
"""

from __future__ import annotations

import keyword
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Protocol

import numpy as np
from pydantic import BaseModel

from study.plugins import resolve
from study.tasks.result import TrialRecord

__all__ = ["PARAMETER_SECTIONS", "TaskSpec", "Simulate", "SimulateBatch", "HandLog",
           "MotorInterface",
           "environment_of", "measures_of", "task_declaration_problems", "UNIT_SUFFIXES",
           "PLAN_COLUMNS_OF_TRIAL", "OUTCOME_COLUMNS", "PARTICIPANT_KIND_COLUMN",
           "RESERVED_COLUMNS"]

PARAMETER_SECTIONS: tuple[str, ...] = ("device", "controller", "environment", "task")
"""The sections of a trial's parameters (fields of a task's parameter model, keys of a protocol)."""

PLAN_COLUMNS_OF_TRIAL: tuple[str, ...] = ("participant", "session", "block", "trial", "repetition",
                                          "condition")
"""The first columns of ``trials.csv``: where the trial stands in the plan."""
OUTCOME_COLUMNS: tuple[str, ...] = ("seed", "status", "duration_s")
"""The columns after the factors' levels: the trial's seed, how it ended and how long it
simulated (s)."""
PARTICIPANT_KIND_COLUMN = "participant_kind"
"""The column that tells logged from synthetic participants (only in a run that has both
kinds or logged ones)."""
RESERVED_COLUMNS: tuple[str, ...] = (*PLAN_COLUMNS_OF_TRIAL, *OUTCOME_COLUMNS, "samples", "kind",
                                     PARTICIPANT_KIND_COLUMN)
"""Columns of ``trials.csv`` that factor, question and measure names may not take."""


class Simulate(Protocol):
    """``simulate(params, participant, rng, **options) -> TrialRecord``: one trial's physics.

    ``params`` is an instance of the task's parameter model, ``participant`` a participant model
    (its motor side moves the handle), ``rng`` the trial's own generator (the task draws what it
    needs from it first; the participant's answers draw from it after). A task with reference
    trials also takes ``kind`` (``"virtual"`` or ``"real"``) and ``reference`` (the measures of
    the real trial before a virtual one, from which it computes comparison measures).
    """

    def __call__(self, params: Any, participant: Any, rng: np.random.Generator,
                 **options: Any) -> TrialRecord: ...


class SimulateBatch(Protocol):
    """``simulate_batch(params, participant, rngs, references) -> [TrialRecord]``: many virtual
    trials of one participant at once, each with the record ``simulate`` gives it alone."""

    def __call__(self, params: Sequence[Any], participant: Any,
                 rngs: Sequence[np.random.Generator],
                 references: Sequence[Mapping[str, float] | None]) -> list[TrialRecord]: ...


@dataclass(frozen=True)
class HandLog:
    """Which per-sample fields of a task's recording hold what a logger at the handle records:
    the handle's motion and the hand's force on it, axis by axis (one field per axis, the
    same axes for all three). A task whose participant moves a handle declares it, so that its
    recordings can be replayed by logged participants (:mod:`study.participants.logged`)."""

    position: tuple[str, ...]
    """Handle position fields, m."""
    velocity: tuple[str, ...]
    """Handle velocity fields, m/s."""
    force: tuple[str, ...]
    """Fields of the force of the hand on the handle, N."""


@dataclass(frozen=True)
class MotorInterface:
    """How a task's simulation moves its participant's hand: the participant's members it calls,
    and those it uses when the participant has them. A participant model (synthetic or logged)
    of the task provides the calls; :func:`study.tasks.check.check_task`, the participant
    checkers and the protocol loader hold a model to them."""

    calls: tuple[str, ...]
    """Members every participant of the task has (callable), e.g. ``("reach",)``."""
    optional: tuple[str, ...] = ()
    """Members the task uses when present (a logged hand's ``pushes``, ``carries_load``)."""
    description: str = ""
    """The calls' signatures and units, in words, for the implementer of a participant."""

    def missing(self, model: Any) -> list[str]:
        """The calls ``model`` (a participant class or instance) lacks."""
        return [name for name in self.calls if not callable(getattr(model, name, None))]


@dataclass(frozen=True)
class TaskSpec:
    """What the platform knows about one task."""

    name: str
    """The ``task.type`` of a protocol."""
    params: type[BaseModel]
    """Model of a trial's parameters, with fields ``device``, ``controller``, ``environment`` and
    ``task`` (a light module: pydantic only)."""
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
    simulate: str
    """``"module:function"`` of its :class:`Simulate`."""
    simulate_batch: str | None = None
    """``"module:function"`` of its :class:`SimulateBatch` (lockstep trials sharing the
    interpreter's cost); None: trials run one by one."""
    reference_trials: bool = False
    """Whether the task has reference trials with the real object (``trial.reference: real``):
    ``simulate(..., kind="real")`` simulates one, and ``simulate(..., reference=measures)``
    compares a virtual trial with the reference trial before it."""
    description: str = ""
    """One line for listings."""
    stability: str | None = None
    """``"module:function"`` of the task's passivity prediction: ``(params, hand_damping)`` ->
    ``{label: margin}``, Colgate's margin (:func:`study.stability.passivity_margin`, in the
    device's damping unit; negative: passivity not guaranteed) of each rendered impedance, the
    hand's damping (N s/m at the handle) added to the device's, for ``study plan --stability``;
    None: the task predicts none."""

    force_sensor: bool = False
    """Whether the task's loop reads a force sensor at the handle and passes it to the chain
    (``ControllerChain.compute(sensed_force=..., applied_torque=...)``): a stage that
    :attr:`~study.control.contract.StageConfig.needs_force_sensor` runs only in such a task."""

    short_trial: tuple[str, ...] = ()
    """``--set`` overrides (``"task.hold_s=0.1"``) that cut a trial short for a contract check
    (``study check``, :func:`study.tasks.check.check_task`) without leaving out what it
    exercises: a short hold, a short chirp; empty: the protocol's trial as it is."""
    environment_kind: str | None = None
    """The kind of registered environment its ``environment`` section names
    (:data:`study.environments.contract.CONTACT_1DOF`); None: the task renders a scene of its
    own."""
    hand_log: HandLog | None = None
    """The fields of its recordings that a logged participant replays (None: its
    participant moves no handle, or its recordings are not replayable)."""
    motor: MotorInterface | None = None
    """How its simulation moves the participant's hand (None: the participant moves nothing
    of its own; it holds the handle, or is absent, and answers)."""

    verdict: tuple[str, str] | None = None
    """The measures (1 or 0) in which the task judges a trial's stability beyond divergence,
    ``(unstable, marginal)`` (a collision's verdict, :mod:`study.stability.verdict`), which the
    run's summary and the generic report count beside the diverged trials; None: a trial is
    judged by its status alone."""

    def judged(self, rows: Iterable[Mapping[str, Any]]) -> dict[str, int] | None:
        """How many of ``rows`` (trials.csv rows: text or numbers) the task judged unstable and
        marginal (its :attr:`verdict` measures above 0; an empty or missing cell counts as 0),
        or None for a task without a verdict."""
        if self.verdict is None:
            return None
        counts = {"unstable": 0, "marginal": 0}
        for row in rows:
            for kind, name in zip(counts, self.verdict):
                counts[kind] += _positive(row.get(name))
        return counts

    def simulator(self) -> Callable[..., TrialRecord]:
        """The task's :class:`Simulate` (imported now)."""

        return resolve(self.simulate)

    def stability_margins(self, params: BaseModel,
                          hand_damping: float = 0.0) -> dict[str, float] | None:
        """The passivity margins of a trial's rendering (see :attr:`stability`), or None."""

        if self.stability is None:
            return None
        return dict(resolve(self.stability)(params, hand_damping))

    def batch_simulator(self) -> Callable[..., list[TrialRecord]] | None:
        """The task's :class:`SimulateBatch` (imported now), or None."""

        return None if self.simulate_batch is None else resolve(self.simulate_batch)


def _positive(value: Any) -> bool:
    """Whether a trials.csv cell (text or a number) holds a number above 0."""
    try:
        return value not in (None, "") and float(value) > 0.0
    except (TypeError, ValueError):
        return False


def environment_of(task: TaskSpec, environment: Any) -> Any:
    """The registered environment ``environment`` (a protocol's section) names for ``task``, or
    None (not registered for the task: a scene the task renders itself)."""
    from study.environments.registry import environment_specs

    kind = environment.get("type") if isinstance(environment, dict) else None
    spec = environment_specs().get(kind) if isinstance(kind, str) else None
    return (spec if spec is not None and task.environment_kind is not None
            and spec.serves == task.environment_kind else None)


def measures_of(task: TaskSpec, environment: Any) -> tuple[str, ...]:
    """A trial's measures: the task's, then those of its environment (see
    :func:`environment_of`)."""
    env = environment_of(task, environment)
    return task.measures + (env.measures if env is not None else ())


UNIT_SUFFIXES = ("_m", "_m_s", "_m_s2", "_n", "_n_m", "_n_s_m", "_n_per_m", "_n_m_per_rad",
                 "_n_m_s_per_rad", "_rad", "_rad_s", "_rad_s2", "_s", "_kg", "_j", "_w", "_hz",
                 "_1")
"""Endings of a per-sample field's name that give its SI unit (``_1``: dimensionless)."""



def _names(kind: str, names: tuple[str, ...], problems: list[str]) -> None:
    if not names:
        problems.append(f"no {kind}")
    if len(set(names)) != len(names):
        problems.append(f"{kind} has duplicate names")
    for name in names:
        if not name.isidentifier() or keyword.iskeyword(name) or name != name.lower():
            problems.append(f"{kind} {name!r} is not a lower-case identifier")


def task_declaration_problems(spec: Any) -> list[str]:
    """What is wrong with a task's record as declared (no import, no run): the registry refuses a
    plug-in with any of these problems."""
    if not isinstance(spec, TaskSpec):
        return [f"a task's record is a TaskSpec, found {type(spec).__name__}"]
    problems: list[str] = []
    if not (isinstance(spec.params, type) and issubclass(spec.params, BaseModel)):
        problems.append("params is not a pydantic model")
    else:
        missing = [s for s in PARAMETER_SECTIONS if s not in spec.params.model_fields]
        if missing:
            problems.append(f"params lacks the sections {missing}")
    if not spec.device_types:
        problems.append("device_types is empty")
    if not spec.state_topic.startswith("/"):
        problems.append(f"state_topic {spec.state_topic!r} is not an absolute topic")
    fields = tuple(name for name, _ in spec.state_fields)
    _names("state field", fields, problems)
    for name, text in spec.state_fields:
        if not name.endswith(UNIT_SUFFIXES):
            problems.append(f"state field {name!r} does not end with a unit ({', '.join(UNIT_SUFFIXES)})")
        if not text.strip():
            problems.append(f"state field {name!r} has no description")
    if spec.hand_log is not None:
        log = spec.hand_log
        axes = {len(log.position), len(log.velocity), len(log.force)}
        if len(axes) != 1 or not 1 <= len(log.position) <= 3:
            problems.append("hand_log needs 1 to 3 position, velocity and force fields alike")
        unknown = [f for f in (*log.position, *log.velocity, *log.force) if f not in fields]
        if unknown:
            problems.append(f"hand_log names fields that are not state fields: {unknown}")
    motor = spec.motor
    if motor is not None and not (isinstance(motor, MotorInterface) and motor.calls and all(
            isinstance(m, str) and m.isidentifier() for m in (*motor.calls, *motor.optional))):
        problems.append(f"motor is a MotorInterface of member names (at least one call), found "
                        f"{motor!r}")
    _names("measure", spec.measures, problems)
    clash = sorted(set(spec.measures) & set(RESERVED_COLUMNS))
    if clash:
        problems.append(f"measures take reserved trials.csv columns {clash}")
    if spec.verdict is not None and (len(spec.verdict) != 2
                                     or not set(spec.verdict) <= set(spec.measures)):
        problems.append(f"verdict names (unstable, marginal) measures of the task, found "
                        f"{spec.verdict!r}")
    bad = [o for o in spec.short_trial if not (isinstance(o, str) and o.split("=", 1)[0]
                                                and "=" in o)]
    if bad:
        problems.append(f"short_trial holds --set overrides 'PATH=VALUE', found {bad}")
    for name in ("simulate", "simulate_batch"):
        value = getattr(spec, name)
        if value is not None and (not isinstance(value, str) or ":" not in value):
            problems.append(f"{name} is not an import string 'module:function', found {value!r}")
    return problems
