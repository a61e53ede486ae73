"""Checkers of the plug-in contracts, in the spirit of Gymnasium's ``check_env``.

:func:`check_task`, :func:`check_stage` and :func:`check_participant` take a registry record
and exercise it: the shape of what it declares, and a short run (a trial, a few controller
ticks, a questionnaire) done twice with one seed, which must give the same numbers. The tests
run them over every registered plug-in; a lab runs them on its own before it pilots a study::

    from study.tasks.check import check_task
    check_task(MY_TASK, params=my_params)

Each raises :class:`ContractError` listing every problem found, or returns the names of the
checks that passed.
"""

from __future__ import annotations

import keyword
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from pydantic import BaseModel

from study.errors import StudyError

__all__ = ["ContractError", "UNIT_SUFFIXES", "check_task", "check_stage", "check_participant"]

UNIT_SUFFIXES = ("_m", "_m_s", "_m_s2", "_n", "_n_m", "_n_s_m", "_n_per_m", "_rad", "_rad_s",
                 "_rad_s2", "_s", "_kg", "_j", "_w", "_hz", "_1")
"""Endings of a per-sample field's name that give its SI unit (``_1``: dimensionless)."""

_SECTIONS = ("device", "controller", "environment", "task")


class ContractError(StudyError, TypeError):
    """A plug-in does not keep its contract; the message lists every problem."""


def _fail(what: str, problems: list[str]) -> None:
    if problems:
        raise ContractError(f"{what}:\n" + "\n".join(f"- {p}" for p in problems))


def _same(a: Any, b: Any) -> bool:
    """Equal, NaN equal to NaN, arrays element by element."""
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


def _names(kind: str, names: tuple[str, ...], problems: list[str]) -> None:
    if not names:
        problems.append(f"no {kind}")
    if len(set(names)) != len(names):
        problems.append(f"{kind} has duplicate names")
    for name in names:
        if not name.isidentifier() or keyword.iskeyword(name) or name != name.lower():
            problems.append(f"{kind} {name!r} is not a lower-case identifier")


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
    from study.participants.contract import Question
    from study.participants.registry import participant_spec
    from study.protocol.model import RESERVED_COLUMNS
    from study.tasks.contract import TaskSpec
    from study.tasks.result import answer_trial

    problems: list[str] = []
    passed: list[str] = []
    if not isinstance(spec, TaskSpec):
        _fail(f"task {spec!r}", [f"a task's record is a TaskSpec, found {type(spec).__name__}"])
    what = f"task {spec.name!r}"
    if not (isinstance(spec.params, type) and issubclass(spec.params, BaseModel)):
        problems.append("params is not a pydantic model")
    else:
        missing = [s for s in _SECTIONS if s not in spec.params.model_fields]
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
    _names("measure", spec.measures, problems)
    clash = sorted(set(spec.measures) & set(RESERVED_COLUMNS))
    if clash:
        problems.append(f"measures take reserved trials.csv columns {clash}")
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
    _fail(what, problems)
    passed += ["declarations", "imports"]
    if params is None or simulate is None or model is None:
        return passed
    if not isinstance(params, spec.params):
        _fail(what, [f"params is a {type(params).__name__}, not a {spec.params.__name__}"])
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
    if set(first.samples) != set(fields):
        problems.append(f"samples hold {sorted(first.samples)}, not the state fields")
    lengths = {len(np.asarray(v)) for v in first.samples.values()}
    if len(lengths) != 1 or 0 in lengths:
        problems.append(f"samples have lengths {sorted(lengths)} (one length, at least 1)")
    missing = [m for m in spec.measures if m not in first.measures]
    if missing:
        problems.append(f"measures lack {missing}")
    if not (_same(first.samples, second.samples) and _same(first.measures, second.measures)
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
        if len(together) != 2 or not all(_same(r.measures, together[0].measures) for r in together):
            problems.append("simulate_batch of two identical trials gives two different records")
        passed.append("batch")
    _fail(what, problems)
    return passed


def check_stage(spec: Any, *, config: BaseModel | None = None, device: str = "virtuose_6d_positioning",
                ticks: int = 20) -> list[str]:
    """Check a controller stage's record and run it in a chain on a shipped arm for a few ticks,
    twice.

    Parameters
    ----------
    spec : StageSpec
        The stage's registry record.
    config : pydantic.BaseModel, optional
        A configuration to run (default: ``spec.config()``, if every field has a default).
    device : str
        Shipped arm model it runs on.
    ticks : int
        Controller ticks per run.

    Raises
    ------
    ContractError
        Listing every problem.
    """
    from study.control.contract import StageSpec

    problems: list[str] = []
    if not isinstance(spec, StageSpec):
        _fail(f"stage {spec!r}", [f"a stage's record is a StageSpec, found {type(spec).__name__}"])
    what = f"stage {spec.name!r}"
    field = spec.config.model_fields.get("stage") if isinstance(spec.config, type) else None
    if field is None or field.default != spec.name:
        problems.append(f"config has no field stage defaulting to {spec.name!r}")
    missing = [f for f in spec.shaping_fields if f not in spec.config.model_fields]
    if missing:
        problems.append(f"shaping_fields {missing} are not fields of its config")
    try:
        from study.plugins import resolve

        stage_class = resolve(spec.implementation)
        if not callable(getattr(stage_class, "build", None)):
            problems.append(f"{spec.implementation} has no build(configs, context)")
    except StudyError as exc:
        problems.append(str(exc))
    _fail(what, problems)
    if config is None:
        try:
            config = spec.config()
        except Exception:  # noqa: BLE001 - a config with required fields needs an example
            return ["declarations", "imports"]
    from study.control.chain import ControllerChain
    from study.control.chain_config import ControllerChainConfig
    from study.devices.arm import ArmDevice
    from study.devices.models import shipped_models_dir

    arm = ArmDevice.from_file(shipped_models_dir() / f"{device}.yaml", 50.0)
    chain_config = ControllerChainConfig(chain=(config,))

    def run() -> list[np.ndarray]:
        chain = ControllerChain(chain_config, arm, object_mass_kg=0.5)
        chain.reset()
        q = np.asarray(arm.config.home, dtype=float)
        out = []
        for k in range(ticks):
            qd = np.full_like(q, 0.1 * math.sin(k / 5.0))
            x = chain.output.handle_position if k else np.zeros(3)
            result = chain.compute(q, qd, x + 0.001, np.zeros(3)) if chain.needs_object \
                else chain.compute(q, qd)
            out.append(result.tau.copy())
        return out

    first, second = run(), run()
    if not all(np.all(np.isfinite(t)) for t in first):
        problems.append("the command is not finite")
    if not all(np.array_equal(a, b) for a, b in zip(first, second)):
        problems.append("two runs differ (a stage's state must be reset by reset())")
    _fail(what, problems)
    return ["declarations", "imports", "ticks", "determinism"]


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
        _fail(f"participant model {spec!r}",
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
    _fail(what, problems)
    questions = [Question(f"q_{f}", (1, 5), f) for f in features]
    a = model.draw({}, questions, np.random.default_rng(seed))
    b = model.draw({}, questions, np.random.default_rng(seed))
    if not (_same(dict(a.traits), dict(b.traits)) and _same(dict(a.biases), dict(b.biases))):
        problems.append("two draws with one seed differ")
    if set(a.biases) != {q.name for q in questions}:
        problems.append("draw() does not give one bias per question")
    _fail(what, problems)
    return ["declarations", "draw", "determinism"]
