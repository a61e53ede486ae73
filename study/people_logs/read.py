"""Read participants' logs: this platform's recordings (MCAP) and CSV files of a device's logger.

A recording of this platform holds everything a logger at the handle records (the task's
:class:`~study.tasks.contract.HandLog` fields), each trial's answers and condition, and the
participant's traits. A CSV log holds one row per sample: time, one to three position columns
and, where a force sensor was read, as many force columns; optional participant, trial,
dropout and rating columns (:class:`~study.people_logs.config.LogFormat`). Without a format a CSV log
follows the convention ``time_s`` (or ``time_ms``), ``x_m``/``y_m``/``z_m`` (or ``_mm``,
``_cm``), ``force_x_n`` ..., ``participant``, ``trial``, ``condition`` and ``rating_<question>``.

Every problem with a log is a :class:`~study.errors.LogError` naming the file, and the row or
trial where it applies.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Iterable

import numpy as np

from study.errors import LogError, RecordingError
from study.files import MANIFEST_FILE
from study.people_logs.config import FORCE_UNITS, POSITION_UNITS, TIME_UNITS, LogColumns, LogFormat
from study.people_logs.trials import LoggedPerson, LoggedTrial

__all__ = ["read_logs", "read_recording", "read_csv_log", "log_files", "EVENTS_TOPIC"]

EVENTS_TOPIC = "/trial/events"
_SUFFIX = re.compile(r"^(?P<stem>.+)_(?P<unit>[A-Za-z]+)$")


def log_files(source: Path) -> list[Path]:
    """The log files ``source`` names: itself, or the ``.mcap`` and ``.csv`` files under the
    folder (recursively, in name order; in a run folder its session recordings only)."""
    if source.is_file():
        return [source]
    if not source.is_dir():
        raise LogError(f"{source}: no such log file or folder")

    # a run folder's own tables (plan, trials) are no logs: only its session recordings are
    kinds = (".mcap",) if (source / MANIFEST_FILE).is_file() else (".mcap", ".csv")
    files = sorted(p for p in source.rglob("*") if p.suffix.lower() in kinds and p.is_file())
    if not files:
        raise LogError(f"{source}: the folder holds no .mcap or .csv log")
    return files


def read_logs(source: Path, fmt: LogFormat | None = None) -> list[LoggedPerson]:
    """Every person logged in ``source`` (a file or a folder), in the order first logged.

    A person logged in several files of one format (sessions) has their trials in file order;
    a person logged in both formats is refused (a recording beside its CSV export would give
    the same trials twice).
    """
    people: dict[str, list[LoggedPerson]] = {}
    formats: dict[str, tuple[str, Path]] = {}
    for path in log_files(source):
        if path.suffix.lower() == ".mcap":
            found = [read_recording(path)]
        else:
            found = read_csv_log(path, fmt)
            if not found:
                raise LogError(f"{path}: the log holds no samples")
        for person in found:
            kind = path.suffix.lower()
            seen = formats.setdefault(person.name, (kind, path))
            if seen[0] != kind:  # a recording and its export, say: the same trials twice
                raise LogError(f"{path}: {person.name} is logged in {seen[1]} too, in another "
                               "format; point the source at one of them")
            people.setdefault(person.name, []).append(person)
    merged = []
    for name, parts in people.items():
        traits = {k: v for part in parts for k, v in part.traits.items()}
        merged.append(LoggedPerson(name, tuple(t for part in parts for t in part.trials), traits))
    return merged


# -- this platform's recordings ------------------------------------------------------------


def read_recording(path: Path) -> LoggedPerson:
    """The participant and usable trials of one session recording of this platform.

    Diverged (``unstable``) trials are left out: they are no movement a hand made.
    """
    import yaml

    from study.recording.reader import inspect_recording, read_attachment, read_topics
    from study.tasks.registry import task_specs

    try:
        info = inspect_recording(path)
        if not info.complete:
            raise LogError(f"{path}: the recording is unfinished ({info.problem or 'no footer'}); "
                           "resume its run first")
        protocol = yaml.load(read_attachment(path, "protocol.yaml").decode("utf-8"),
                             Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))  # libyaml's
    except RecordingError as exc:
        raise LogError(f"{path}: not a recording of this platform ({exc})") from None
    task_name = (protocol.get("task") or {}).get("type") if isinstance(protocol, dict) else None
    task = task_specs().get(task_name) if isinstance(task_name, str) else None
    if task is None:
        raise LogError(f"{path}: its protocol's task {task_name!r} is not a registered task")
    if task.hand_log is None:
        raise LogError(f"{path}: task {task.name} records no hand on a handle to replay")
    log = task.hand_log
    try:
        frames = read_topics(path, topics=[task.state_topic, EVENTS_TOPIC])
    except RecordingError as exc:
        raise LogError(str(exc)) from None
    if task.state_topic not in frames:
        raise LogError(f"{path}: no {task.state_topic} topic (the {task.name} task's samples): "
                       "nothing to replay")
    if EVENTS_TOPIC not in frames:
        raise LogError(f"{path}: no {EVENTS_TOPIC} topic: the trials cannot be told apart")
    state, events = frames[task.state_topic], frames[EVENTS_TOPIC]
    missing = [f for f in (*log.position, *log.velocity, *log.force) if f not in state.columns]
    if missing:
        raise LogError(f"{path}: {task.state_topic} lacks the fields {missing}")
    meta = info.metadata.get("session", {})
    ends = events[events["event"] == "trial_end"]
    trials = []
    for end in ends.itertuples(index=False):
        if end.status == "unstable":
            continue
        rows = state[state["trial"] == int(end.trial)]
        if rows.empty:
            raise LogError(f"{path}: trial {end.trial} has an end event but no samples")
        measures = end.measures if isinstance(end.measures, dict) else {}
        movement = measures.get("movement_time_s")
        real = end.condition == "real" and not end.levels
        trials.append(LoggedTrial(
            source=str(path), trial=int(end.trial),
            time_s=rows["t"].to_numpy(dtype=float) - float(rows["t"].iloc[0]),
            position_m=rows[list(log.position)].to_numpy(dtype=float),
            force_n=rows[list(log.force)].to_numpy(dtype=float),
            ratings={k: int(v) for k, v in (end.ratings or {}).items() if v is not None},
            condition=str(end.condition), kind="real" if real else "virtual",
            movement_time_s=float(movement) if isinstance(movement, (int, float))
            and math.isfinite(movement) else None,
            task=task.name, velocity_m_s=rows[list(log.velocity)].to_numpy(dtype=float),
            measures={k: float(v) for k, v in measures.items() if isinstance(v, (int, float))},
            status=str(end.status)))
    if not trials:
        raise LogError(f"{path}: the recording holds no trial that can be replayed")
    traits = {}
    for key, value in meta.items():
        if key.startswith("trait."):
            try:
                traits[key[len("trait."):]] = float(value)
            except ValueError:
                continue
    return LoggedPerson(meta.get("participant") or path.stem, tuple(trials), traits)


# -- CSV logs --------------------------------------------------------------------------------


def _unit(kind: str, unit: str, allowed: dict[str, float], path: Path, where: str) -> float:
    if unit not in allowed:
        raise LogError(f"{path}: {where}: unknown unit {unit!r} of {kind} (allowed: "
                       f"{', '.join(allowed)})")
    return allowed[unit]


def _conventional(path: Path, header: list[str]) -> tuple[LogColumns, dict[str, str]]:
    """The columns and units of a CSV log that follows the naming convention."""
    def with_stem(stem: str) -> list[tuple[str, str]]:
        out = []
        for name in header:
            m = _SUFFIX.match(name)
            if m and m.group("stem") == stem:
                out.append((name, m.group("unit")))
        return out

    times = with_stem("time")
    if not times:
        raise LogError(f"{path}: missing column time_s (a CSV log without a format names its "
                       f"columns time_s, x_m, ..., force_x_n, ...; found {', '.join(header)})")
    position, force, units = [], [], {"time": times[0][1]}
    for axis in "xyz":
        for name, unit in with_stem(axis):
            position.append(name)
            units.setdefault("position", unit)
            if unit != units["position"]:
                raise LogError(f"{path}: column {name}: positions in two units "
                               f"({units['position']} and {unit})")
        for name, unit in with_stem(f"force_{axis}"):
            force.append(name)
            units.setdefault("force", {"n": "N", "mn": "mN"}.get(unit.lower(), unit))
    if not position:
        raise LogError(f"{path}: missing position columns x_m (and y_m, z_m); found "
                       f"{', '.join(header)}")
    ratings = {name[len("rating_"):]: name for name in header if name.startswith("rating_")}
    columns = LogColumns(
        time=times[0][0], position=position, force=force or None,
        participant="participant" if "participant" in header else None,
        trial="trial" if "trial" in header else None,
        condition="condition" if "condition" in header else None, ratings=ratings)
    return columns, units


def read_csv_log(path: Path, fmt: LogFormat | None = None) -> list[LoggedPerson]:
    """The people and trials of a CSV log.

    Lost samples (a non-zero ``dropout`` flag, or a missing position) are kept as NaN
    positions: bridging them is the replay's (:mod:`study.people_logs.signal`), which knows how long a
    gap it can bridge.

    Raises
    ------
    LogError
        A missing column, a unit it does not know, a time that does not increase within a trial,
        a force column per position column missing, non-numeric values, or answers that change
        within a trial.
    """
    import pandas as pd

    delimiter = fmt.delimiter if fmt is not None else ","
    try:
        table = pd.read_csv(path, sep=delimiter, engine="c")
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise LogError(f"{path}: cannot read as CSV: {exc}") from None
    header = [str(c) for c in table.columns]
    if fmt is None:
        columns, units = _conventional(path, header)
        named = {"time": f"column {columns.time}", "position": f"column {columns.position[0]}",
                 "force": f"column {columns.force[0]}" if columns.force else "force"}
    else:
        columns, units = fmt.columns, dict(fmt.units)
        named = {kind: f"units.{kind}" for kind in ("time", "position", "force")}
    wanted = [columns.time, *columns.position, *(columns.force or ()),
              *(c for c in (columns.participant, columns.trial, columns.condition,
                            columns.dropout) if c),
              *columns.ratings.values()]
    missing = [c for c in dict.fromkeys(wanted) if c not in header]
    if missing:
        raise LogError(f"{path}: missing column{'s' if len(missing) > 1 else ''} "
                       f"{', '.join(missing)} (columns: {', '.join(header)})")
    if columns.force is not None and len(columns.force) != len(columns.position):
        raise LogError(f"{path}: {len(columns.force)} force columns for "
                       f"{len(columns.position)} position columns (one per axis)")
    time_scale = _unit("time", units.get("time", "s"), TIME_UNITS, path, named["time"])
    position_scale = _unit("position", units.get("position", "m"), POSITION_UNITS, path,
                           named["position"])
    force_scale = _unit("force", units.get("force", "N"), FORCE_UNITS, path, named["force"])
    numeric = [columns.time, *columns.position, *(columns.force or ())]
    values = {}
    for name in dict.fromkeys(numeric):
        col = pd.to_numeric(table[name], errors="coerce")
        bad = col.isna() & table[name].notna()
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0]) + 2  # 1-based, after the header
            raise LogError(f"{path}:{row}: column {name}: {table[name].iloc[row - 2]!r} is not "
                           "a number")
        values[name] = col.to_numpy(dtype=float)
    time = values[columns.time] * time_scale
    if np.isnan(time).any():
        row = int(np.flatnonzero(np.isnan(time))[0]) + 2
        raise LogError(f"{path}:{row}: column {columns.time}: no time")
    position = np.column_stack([values[c] for c in columns.position]) * position_scale
    if columns.dropout is not None:
        lost = pd.to_numeric(table[columns.dropout], errors="coerce").fillna(0).to_numpy() != 0
        position[lost] = np.nan
    force = (None if columns.force is None
             else np.column_stack([values[c] for c in columns.force]) * force_scale)
    people_col = (table[columns.participant].astype(str).to_numpy() if columns.participant
                  else np.full(len(table), path.stem, dtype=object))
    trial_col = (table[columns.trial].to_numpy() if columns.trial
                 else np.zeros(len(table), dtype=int))
    people: dict[str, list[LoggedTrial]] = {}
    order = _runs(people_col, trial_col)
    for person, trial, rows in order:
        t = time[rows]
        steps = np.diff(t)
        if steps.size and not (steps > 0).all():
            k = int(np.flatnonzero(steps <= 0)[0])
            what = "repeats" if steps[k] == 0 else "goes back"
            raise LogError(f"{path}:{int(rows[k + 1]) + 2}: time {what} within trial {trial} "
                           f"({t[k]:.6g} s then {t[k + 1]:.6g} s)")
        if force is not None and np.isnan(force[rows]).any():
            k = int(np.flatnonzero(np.isnan(force[rows]).any(axis=1))[0])
            raise LogError(f"{path}:{int(rows[k]) + 2}: trial {trial}: a force is missing")
        ratings = {}
        for question, column in columns.ratings.items():
            answers = pd.to_numeric(table[column].iloc[rows], errors="coerce").dropna().unique()
            if len(answers) > 1:
                raise LogError(f"{path}: trial {trial}: column {column} holds several answers "
                               f"({', '.join(str(a) for a in answers[:3])})")
            if len(answers) == 1:
                if float(answers[0]) != int(answers[0]):
                    raise LogError(f"{path}: trial {trial}: column {column}: {answers[0]} is "
                                   "not a whole answer")
                ratings[question] = int(answers[0])
        condition = ""
        if columns.condition is not None:
            labels = table[columns.condition].iloc[rows].dropna().astype(str).unique()
            if len(labels) > 1:
                raise LogError(f"{path}: trial {trial}: column {columns.condition} holds several "
                               f"conditions ({', '.join(labels[:3])})")
            condition = str(labels[0]) if len(labels) else ""
        people.setdefault(person, []).append(LoggedTrial(
            source=str(path), trial=_trial_number(trial), time_s=t - t[0],
            position_m=position[rows], force_n=None if force is None else force[rows],
            ratings=ratings, condition=condition))
    return [LoggedPerson(name, tuple(trials)) for name, trials in people.items()]


def _trial_number(value: object) -> int:
    try:
        return int(value)  # type: ignore[call-overload]
    except (TypeError, ValueError):
        return 0


def _runs(people: np.ndarray, trials: np.ndarray) -> Iterable[tuple[str, object, np.ndarray]]:
    """(person, trial, row indices) of each trial, in order of first appearance (a trial's rows
    need not be contiguous, but each keeps its order)."""
    groups: dict[tuple[str, object], list[int]] = {}
    for i, key in enumerate(zip(people.tolist(), trials.tolist())):
        groups.setdefault(key, []).append(i)
    return [(str(p), t, np.asarray(rows)) for (p, t), rows in groups.items()]
