"""The checker of the participant-model contract (see :mod:`study.tasks.check`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from study.contract_check import ContractError, fail, same
from study.participants.contract import LoggedSpec, ParticipantSpec, Question
from study.participants.population import TraitDistribution, TraitRange, range_problem

__all__ = ["ContractError", "check_participant", "participant_declaration_problems",
           "logged_declaration_problems", "motor_problems"]

_REPLAY_MEMBERS = ("from_log", "for_trial", "frame_of", "trial_length_s", "handle_track",
                   "replay", "rate")
"""What every logged participant model has, whatever its task (:class:`LoggedSpec`)."""


def participant_declaration_problems(spec: Any) -> list[str]:
    """What is wrong with a participant model's record as declared (no run): the registry
    refuses a plug-in with any of these problems."""

    if not isinstance(spec, ParticipantSpec):
        return [f"a participant model's record is a ParticipantSpec, found {type(spec).__name__}"]
    problems: list[str] = []
    model = spec.model
    for member in ("draw", "rate", "rate_many"):
        if not callable(getattr(model, member, None)):
            problems.append(f"{getattr(model, '__name__', model)!r} has no {member}()")
    population = getattr(model, "population", None)
    if not isinstance(population, Mapping) or not all(
            isinstance(d, TraitDistribution) for d in population.values()):
        problems.append("population is not a mapping of TraitDistribution")
        population = {}
    ranges = getattr(model, "trait_ranges", {})
    if not isinstance(ranges, Mapping) or not all(isinstance(r, TraitRange)
                                                  for r in ranges.values()):
        problems.append("trait_ranges is not a mapping of TraitRange")
        ranges = {}
    for name, limits in ranges.items():
        if name not in population:
            problems.append(f"trait_ranges names {name!r}, which is not a trait of population")
        elif not limits.low <= limits.high:
            problems.append(f"trait_ranges[{name!r}] is empty: low {limits.low} > high "
                            f"{limits.high}")
        else:
            problem = range_problem(population[name], limits)
            if problem:
                problems.append(f"population[{name!r}]: {problem}")
    fit = getattr(spec, "fit", None)
    if fit is not None and (not isinstance(fit, str) or ":" not in fit):
        problems.append(f"fit {fit!r} is not a 'module:function' import string")
    features = getattr(model, "features", ())
    if not features or not all(isinstance(f, str) for f in features):
        problems.append("features is empty: no question can ask anything")
    return problems


def logged_declaration_problems(spec: Any) -> list[str]:
    """What is wrong with a logged participant model's record as declared (no run): the
    registry refuses a plug-in with any of these problems."""
    if not isinstance(spec, LoggedSpec):
        return [f"a logged participant model's record is a LoggedSpec, found "
                f"{type(spec).__name__}"]
    problems = [f"{spec.model!r} has no {m}()" for m in _REPLAY_MEMBERS
                if not callable(getattr(spec.model, m, None))]
    modes = getattr(spec.model, "modes", ())
    if not modes or not set(modes) <= {"position", "force"}:
        problems.append(f"modes {modes!r} must name position and/or force")
    return problems


def motor_problems(model: Any, motor: Any, task: str) -> list[str]:
    """The calls of ``task``'s motor interface ``motor`` (its
    :attr:`~study.tasks.contract.TaskSpec.motor`; None: its participant moves nothing) that
    ``model`` lacks."""
    if motor is None:
        return []
    return [f"{getattr(model, '__name__', model)!r} lacks {name}() of the motor interface of "
            f"task {task}" for name in motor.missing(model)]


def check_participant(spec: Any, *, seed: int = 0, motor: Any = None) -> list[str]:
    """Check a participant model's record: its declarations, the motor interface ``motor`` of
    its task if given (:attr:`~study.tasks.contract.TaskSpec.motor`), and drawing twice with one
    seed (the same traits and one response bias per question). Answers are checked by
    :func:`study.tasks.check.check_task`, from a trial's measures.

    Raises
    ------
    ContractError
        Listing every problem.
    """

    what = (f"participant model {getattr(spec, 'name', spec)!r} of task "
            f"{getattr(spec, 'task', '?')!r}")
    fail(what, participant_declaration_problems(spec))
    model = spec.model
    features = model.features
    problems: list[str] = motor_problems(model, motor, spec.task)
    questions = [Question(f"q_{f}", (1, 5), f) for f in features]
    a = model.draw({}, questions, np.random.default_rng(seed))
    b = model.draw({}, questions, np.random.default_rng(seed))
    if not (same(dict(a.traits), dict(b.traits)) and same(dict(a.biases), dict(b.biases))):
        problems.append("two draws with one seed differ")
    if set(a.biases) != {q.name for q in questions}:
        problems.append("draw() does not give one bias per question")
    fail(what, problems)
    return ["declarations", *(["motor"] if motor is not None else []), "draw", "determinism"]


def check_logged(spec: Any, protocol: Any, *, seed: int = 0) -> list[str]:
    """Check a logged participant model's record on a protocol's logged people: its
    declarations and the task's motor interface, then the first person's first logged trial
    replayed twice through the task (one seed, the same record), its handle's path read back
    from the recording (:meth:`handle_track`) and its answers.

    Parameters
    ----------
    spec : LoggedSpec
        The record.
    protocol : study.protocol.Protocol
        A loaded protocol of ``spec``'s task with ``participants.logged`` (its logs read).

    Raises
    ------
    ContractError
        Listing every problem.
    """
    what = f"logged participant model of task {getattr(spec, 'task', '?')!r}"
    fail(what, logged_declaration_problems(spec))
    cast = getattr(protocol, "logged", None)
    if cast is None or not len(cast):
        fail(what, ["the protocol has no logged people to replay (participants.logged)"])
    problems = motor_problems(spec.model, protocol.task.motor, spec.task)
    fail(what, problems)
    rng = np.random.default_rng(seed)
    rater = protocol.participant_model.model.draw(protocol.spec.participants.population,
                                                  list(protocol.questions), rng)
    person = spec.model.from_log(cast.people[0], protocol.spec.participants.logged, rater,
                                 cast.ratings_from_log[0]).for_trial(1)
    params = protocol.trial_params(protocol.conditions[0])
    simulate = protocol.task.simulator()
    one, two = (simulate(params, person, np.random.default_rng(seed)) for _ in range(2))
    if not (same(one.samples, two.samples) and same(one.measures, two.measures)):
        problems.append("two replays of one logged trial with one seed differ")
    axes, track = person.handle_track(one.samples)
    track = np.asarray(track, dtype=float)
    length = len(next(iter(one.samples.values())))
    if len(axes) < 1 or track.shape[0] != length or not np.all(np.isfinite(track)):
        problems.append(f"handle_track gave {track.shape} for {length} samples (one finite "
                        "row per sample)")
    answers = person.rate(one.measures, list(protocol.questions), np.random.default_rng(seed))
    if set(answers) != {q.name for q in protocol.questions}:
        problems.append("rate() does not answer every question of the protocol")
    fail(what, problems)
    return ["declarations", "motor", "replay", "determinism", "handle track", "answers"]
