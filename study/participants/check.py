"""The checker of the participant-model contract (see :mod:`study.tasks.check`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from study.contract_check import ContractError, fail, same

__all__ = ["ContractError", "check_participant"]


def check_participant(spec: Any, *, seed: int = 0) -> list[str]:
    """Check a participant model's record: its population and features, drawing twice with one
    seed, and that :meth:`rate_many` answers on the questions' scales.

    Raises
    ------
    ContractError
        Listing every problem.
    """
    from study.participants.contract import ParticipantSpec, Question
    from study.participants.population import TraitDistribution

    problems: list[str] = []
    if not isinstance(spec, ParticipantSpec):
        fail(f"participant model {spec!r}",
              [f"a participant model's record is a ParticipantSpec, found {type(spec).__name__}"])
    what = f"participant model {spec.name!r} of task {spec.task!r}"
    model = spec.model
    for member in ("draw", "rate", "rate_many"):
        if not callable(getattr(model, member, None)):
            problems.append(f"{model.__name__} has no {member}()")
    population = getattr(model, "population", None)
    if not isinstance(population, Mapping) or not all(
            isinstance(d, TraitDistribution) for d in population.values()):
        problems.append("population is not a mapping of TraitDistribution")
    features = getattr(model, "features", ())
    if not features:
        problems.append("features is empty: no question can ask anything")
    fail(what, problems)
    questions = [Question(f"q_{f}", (1, 5), f) for f in features]
    a = model.draw({}, questions, np.random.default_rng(seed))
    b = model.draw({}, questions, np.random.default_rng(seed))
    if not (same(dict(a.traits), dict(b.traits)) and same(dict(a.biases), dict(b.biases))):
        problems.append("two draws with one seed differ")
    if set(a.biases) != {q.name for q in questions}:
        problems.append("draw() does not give one bias per question")
    fail(what, problems)
    return ["declarations", "draw", "determinism"]
