"""The checker of the participant-model contract (see :mod:`study.tasks.check`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from study.contract_check import ContractError, fail, same
from study.participants.contract import ParticipantSpec, Question
from study.participants.population import TraitDistribution, TraitRange, range_problem

__all__ = ["ContractError", "check_participant", "participant_declaration_problems"]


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


def check_participant(spec: Any, *, seed: int = 0) -> list[str]:
    """Check a participant model's record: its declarations, and drawing twice with one seed
    (the same traits and one response bias per question). Answers are checked by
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
    problems: list[str] = []
    questions = [Question(f"q_{f}", (1, 5), f) for f in features]
    a = model.draw({}, questions, np.random.default_rng(seed))
    b = model.draw({}, questions, np.random.default_rng(seed))
    if not (same(dict(a.traits), dict(b.traits)) and same(dict(a.biases), dict(b.biases))):
        problems.append("two draws with one seed differ")
    if set(a.biases) != {q.name for q in questions}:
        problems.append("draw() does not give one bias per question")
    fail(what, problems)
    return ["declarations", "draw", "determinism"]
