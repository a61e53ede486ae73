"""The logged participants of a protocol, read and checked when the protocol is loaded.

Everything a logged participant will need is checked before anything is written: the logs read,
each logged trial laid onto the task (with the parameters of every condition), a force-driven
log long enough for the trials it drives, and logged answers only where the logged trials are of
the planned conditions.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from study.errors import LogError
from study.files import file_sha256
from study.people_logs.read import log_files, read_logs
from study.people_logs.replay import lay_onto
from study.protocol.plan import condition_label, make_plan

__all__ = ["LoggedCast", "load_cast"]


@dataclass(frozen=True)
class LoggedCast:
    """The logged people of a protocol, ready to be replayed.

    Attributes
    ----------
    people : tuple of LoggedPerson
        One per logged participant (``sub-01`` ...), with their usable trials only.
    ratings_from_log : tuple of bool
        Per person: whether the answers are the logged ones.
    warnings : tuple of str
        Logged trials left out (``skip_unusable_trials``), one line per person.
    """

    people: tuple[Any, ...]
    ratings_from_log: tuple[bool, ...]
    warnings: tuple[str, ...] = ()
    base: str = ""
    """The folder the protocol's relative ``source`` was resolved against (absolute)."""
    files: tuple[tuple[str, str], ...] = ()
    """(file within the source folder, or "" for a source that is a file; sha256) of every log
    read (:attr:`~study.protocol.load.Protocol.inputs` holds them for the run's manifest)."""

    def __len__(self) -> int:
        return len(self.people)


def load_cast(protocol: Any, base: str | Path | None = None) -> LoggedCast:
    """Read and check ``protocol``'s ``participants.logged`` (a loaded
    :class:`~study.protocol.load.Protocol`); a relative ``source`` is resolved against ``base``
    (default: the protocol file's folder; a run folder's copy of the protocol gives the folder
    its run resolved against, from the manifest).

    Raises
    ------
    ProtocolError
        A declaration the task cannot replay (no logged model, a mode it cannot drive, more
        logged people than participants, logged answers that do not fit).
    LogError
        A log that cannot be read or replayed, naming the file and the problem.
    """
    from study.participants.registry import logged_spec

    spec, source, task = protocol.spec, protocol.source, protocol.task
    config = spec.participants.logged
    try:
        model = logged_spec(task.name).model
    except KeyError as exc:
        raise source.error("participants.logged", str(exc.args[0])) from None
    if config.mode not in model.modes:
        raise source.error("participants.logged.mode",
                           f"task {task.name} replays logs in mode {', '.join(model.modes)} "
                           f"only, not {config.mode}")
    base = Path(base if base is not None else Path(protocol.file).parent).resolve()
    path = base / config.source
    people = read_logs(path, config.format)
    files = tuple((f.relative_to(path).as_posix() if path.is_dir() else "", file_sha256(f))
                  for f in log_files(path))
    count = spec.participants.count
    if len(people) > count:
        raise source.error("participants.count",
                           f"the logs in {config.source} hold {len(people)} people, more "
                           f"than the {count} participants of the study")
    params = [protocol.trial_params(c) for c in protocol.conditions]
    if task.reference_trials:
        params.append(protocol.reference_params())
    usable, warnings = [], []
    for person in people:
        kept, problems = [], []
        for trial in person.trials:
            problem = _replay_problem(model, trial, config, params)
            if problem is None:
                kept.append(trial)
            elif config.skip_unusable_trials:
                problems.append(problem)
            else:
                raise LogError(problem)
        if not kept:
            raise LogError(f"{config.source}: no trial of {person.name} can be replayed"
                           + (f" ({problems[0]})" if problems else ""))
        if problems:
            warnings.append(f"{len(problems)} of {len(person.trials)} logged trials of "
                            f"{person.name} cannot be replayed and are left out; first: "
                            f"{problems[0]}")
        usable.append(replace(person, trials=tuple(kept)))
    from_log = tuple(_answers_from_log(protocol, config.ratings, i, p)
                     for i, p in enumerate(usable))
    return LoggedCast(tuple(usable), from_log, tuple(warnings), str(base), files)


def _replay_problem(model: Any, trial: Any, config: Any, params: list[Any]) -> str | None:
    """Why ``trial`` cannot be replayed with some of ``params`` (None if it can)."""

    where = f"{trial.source}: trial {trial.trial}"
    for p in params:
        try:
            replay = lay_onto(trial, model.frame_of(p), config.mapping, where)
        except LogError as exc:
            return str(exc)
        length = model.trial_length_s(p, replay)
        # n samples cover n periods: the last sample's force is held over the last one
        if (config.mode == "force" and not replay.holds
                and replay.end_s + replay.period_s < length - 1e-6):
            return (f"{where}: the log lasts {replay.end_s:.3f} s, shorter than a trial "
                    f"({length:.3f} s) that its force drives")
        if replay.movement_time_s > p.task.time_limit_s:
            return (f"{where}: its movement lasts {replay.movement_time_s:.3f} s, longer than "
                    f"task.time_limit_s {p.task.time_limit_s} s")
    return None


def _answers_from_log(protocol: Any, ratings: str, index: int, person: Any) -> bool:
    """Whether person ``index``'s answers are the logged ones (``ratings``: auto, log, model)."""
    if ratings == "model":
        return False

    questions = [q.name for q in protocol.questions]
    source = protocol.source
    planned = make_plan(protocol).for_participant(index)
    problem = None
    for k, trial in enumerate(planned):
        logged = person.trials[k % len(person.trials)]
        answered = trial.kind != "real"
        if answered and not all(q in logged.ratings for q in questions):
            missing = [q for q in questions if q not in logged.ratings]
            problem = (f"{logged.source}: trial {logged.trial} has no logged answer to "
                       f"{', '.join(missing)}")
        elif condition_label(trial) != logged.condition or trial.kind != logged.kind:
            problem = (f"{logged.source}: trial {logged.trial} is of condition "
                       f"{logged.condition or '(none)'}, planned trial {trial.trial} of "
                       f"{person.name}'s replay is {condition_label(trial)}")
        if problem:
            break
    if problem is None:
        return True
    if ratings == "log":
        raise source.error("participants.logged.ratings",
                           f"log needs a logged answer to every question after a trial of the "
                           f"planned condition: {problem}")
    return False
