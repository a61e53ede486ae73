"""The checker of the task contract, in the spirit of Gymnasium's ``check_env``.

:func:`check_task` (and :func:`study.control.check.check_stage`,
:func:`study.participants.check.check_participant` for the other contracts) take a registry
record and exercise it: the shape of what it declares, and a short run (a trial, a few controller
ticks, a questionnaire) done twice with one seed, which must give the same numbers. The tests
run them over every registered plug-in; a lab runs them on its own before it pilots a study::
    from study.tasks.check import check_task
    check_task(MY_TASK, params=my_params)

Each raises :class:`ContractError` listing every problem found, or returns the names of the
checks that passed.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pydantic import BaseModel

from study.contract_check import ContractError, fail, same
from study.errors import StudyError
from study.participants.check import motor_problems
from study.participants.contract import Question
from study.tasks.contract import (MotorInterface, TaskSpec, environment_of,
                                 task_declaration_problems)
from study.tasks.result import answer_trial

__all__ = ["ContractError", "check_task"]

def _environment_fields(spec: Any, params: BaseModel) -> tuple[tuple[str, str], ...]:
    """The state fields the trial's registered environment records after the task's."""

    environment = getattr(params, "environment", None)
    dumped = environment.model_dump() if isinstance(environment, BaseModel) else None
    env = environment_of(spec, dumped)
    return env.state_fields if env is not None else ()


def check_task(spec: Any, *, params: BaseModel | None = None, participant: str = "synthetic",
               seed: int = 0) -> list[str]:
    """Check a task's record and run one short trial twice.

    Parameters
    ----------
    spec : TaskSpec
        The task's registry record.
    params : pydantic.BaseModel, optional
        Parameters of a short trial (an instance of ``spec.params``); without them only the
        declarations are checked.
    participant : str
        Participant model (registered for the task) that performs the trial.
    seed : int
        Seed of the trial's generator and the participant's.

    Raises
    ------
    ContractError
        Listing every problem.
    """
    from study.participants.registry import participant_spec

    passed: list[str] = []
    what = f"task {getattr(spec, 'name', spec)!r}"
    problems = task_declaration_problems(spec)
    if not isinstance(spec, TaskSpec):
        fail(what, problems)
    try:
        simulate = spec.simulator()
        batch = spec.batch_simulator()
    except StudyError as exc:
        problems.append(str(exc))
        simulate = batch = None
    try:
        model = participant_spec(participant, spec.name).model
    except KeyError as exc:
        problems.append(str(exc.args[0]))
        model = None
    if model is not None and isinstance(spec.motor, MotorInterface):
        problems += motor_problems(model, spec.motor, spec.name)
    fail(what, problems)
    passed += ["declarations", "imports"]
    if params is None or simulate is None or model is None:
        return passed
    if not isinstance(params, spec.params):
        fail(what, [f"params is a {type(params).__name__}, not a {spec.params.__name__}"])
    questions = [Question(f"q_{f}", (1, 7), f) for f in model.features]

    def one() -> tuple[Any, Any]:
        who = model.draw({}, questions, np.random.default_rng(seed))
        rng = np.random.default_rng(seed)
        record = simulate(params, who, rng)
        return record, answer_trial(who, questions, "virtual", record, rng)

    (first, answered), (second, _) = one(), one()
    if first.status not in ("ok", "unstable", "time_limit"):
        problems.append(f"status {first.status!r} is not ok, unstable or time_limit")
    if first.period_ns <= 0:
        problems.append(f"period_ns {first.period_ns} is not positive")
    fields = spec.state_fields + _environment_fields(spec, params)
    if set(first.samples) != {name for name, _ in fields}:
        problems.append(f"samples hold {sorted(first.samples)}, not the state fields")
    lengths = {len(np.asarray(v)) for v in first.samples.values()}
    if len(lengths) != 1 or 0 in lengths:
        problems.append(f"samples have lengths {sorted(lengths)} (one length, at least 1)")
    missing = [m for m in spec.measures if m not in first.measures]
    if missing:
        problems.append(f"measures lack {missing}")
    if not (same(first.samples, second.samples) and same(first.measures, second.measures)
            and first.status == second.status):
        problems.append("two runs with one seed differ (draw every random number from the "
                        "trial's generator)")
    for q in questions:
        rating = answered.ratings[q.name]
        if rating is not None and not q.scale[0] <= rating <= q.scale[1]:
            problems.append(f"answer {rating} to {q.name} is off its scale {q.scale}")
    passed += ["short trial", "determinism", "answers"]
    if batch is not None:
        who = model.draw({}, questions, np.random.default_rng(seed))
        together = batch([params, params], who,
                         [np.random.default_rng(seed), np.random.default_rng(seed)], [None, None])
        if len(together) != 2 or not all(same(r.measures, together[0].measures) for r in together):
            problems.append("simulate_batch of two identical trials gives two different records")
        passed.append("batch")
    if spec.stability is not None:
        try:
            margins = spec.stability_margins(params)
        except StudyError as exc:
            margins = None
            problems.append(f"stability: {exc}")
        if margins is not None and not (margins and all(
                isinstance(k, str) and isinstance(v, float) and not math.isnan(v)
                for k, v in margins.items())):
            problems.append(f"stability gives {margins!r}, not labels with margins (floats)")
        passed.append("stability")
    fail(what, problems)
    return passed
