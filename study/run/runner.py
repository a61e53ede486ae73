"""Work through a plan: the run folder, its sessions, resume and parallel simulation.

Run folder (created only after the protocol and the plan validated)::

    DIR/protocol.yaml              exact copy of the input
    DIR/plan.csv                   the whole schedule, written before the first trial
    DIR/manifest.json              versions, protocol sha256, seed, wall-clock times, status
    DIR/trials.csv                 one row per finished trial
    DIR/sub-01/sub-01_ses-01.mcap  one recording per participant-session

``trials.csv`` only ever grows while a run goes on: a row is appended (and synced to disk) once the
trial's recording is on disk. When the run ends the file is rewritten in plan order, so a run with
``jobs > 1``, a resumed run and an uninterrupted run leave byte-identical files. With ``jobs > 1``
or ``--dask`` worker processes simulate the trials and this process records them (one writer,
as with one job).
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import time
from collections import deque
from dataclasses import dataclass
from datetime import datetime, timezone
from importlib.metadata import PackageNotFoundError, version
from itertools import islice
from pathlib import Path
from typing import Any, Callable, Iterator

from study import __version__
from study.errors import RecordingError, RunFolderError
from study.files import atomic_write
from study.protocol.plan import plan_csv
from study.protocol.schedule import Plan
from study.protocol.validated import Protocol
from study.recording import EVENTS_TOPIC, is_complete, read_topics
from study.run.folder import (LOCK_FILE, MANIFEST_FILE, PLAN_FILE, PROTOCOL_FILE, REPLACED_FOLDER,
                              TRIALS_FILE, RunLock, csv_line, read_trial_rows, recording_path,
                              trial_columns)
from study.parallel import check_workers, dask_client, worker_pool
from study.run.session import (SessionJob, run_session, session_pieces,
                               simulate_piece)
from study.tasks.result import TrialResult

__all__ = ["RunSummary", "RunTerminated", "run_study"]


class RunTerminated(BaseException):
    """Raised in the runner's process on SIGTERM (``study run`` installs the handler), so that
    the run ends as an interrupted one: its manifest says so and ``--resume`` finishes it."""

_PACKAGES = ("numpy", "scipy", "pandas", "statsmodels", "pymunk", "pin", "mcap", "pydantic")


@dataclass(frozen=True)
class RunSummary:
    """What a call of :func:`run_study` did."""

    folder: Path
    """The run folder."""
    planned: int
    """Trials in the plan."""
    already_done: int
    """Trials finished by an earlier, interrupted run (resume)."""
    ran: int
    """Trials run by this call."""
    unstable: int
    """Trials of the whole run whose simulation diverged."""
    judged: dict[str, int] | None = None
    """Trials of the whole run the task judged ``unstable`` and ``marginal`` (its
    :attr:`~study.tasks.contract.TaskSpec.verdict` measures); None for a task without a
    verdict."""


def _versions() -> dict[str, str]:
    out = {"study": __version__, "python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:  # pragma: no cover - all are dependencies
            out[name] = "unknown"
    return out


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _occupied(folder: Path) -> bool:
    """Whether ``folder`` holds anything but its lock."""
    return folder.is_dir() and any(entry.name != LOCK_FILE for entry in folder.iterdir())


def _is_run_folder(folder: Path) -> bool:
    """A run folder: its manifest, or the manifest of the run a killed ``--force`` moved aside."""
    return (folder / MANIFEST_FILE).is_file() or (folder / REPLACED_FOLDER / MANIFEST_FILE).is_file()


def _refuse(folder: Path, resume: bool, force: bool) -> None:
    """Refuse, before anything is written or locked, what the folder cannot be used for."""
    if resume and force:
        raise RunFolderError("--resume and --force exclude each other")
    if folder.exists() and not folder.is_dir():
        raise RunFolderError(f"{folder}: exists and is not a folder")
    if not _occupied(folder):
        return
    if not (resume or force):
        raise RunFolderError(f"{folder}: the folder is not empty; use --resume to finish the run "
                             "in it or --force to replace it")
    if force:
        if folder.is_symlink():
            raise RunFolderError(f"{folder}: is a symbolic link; --force replaces only a run "
                                 "folder named by its own path")
        here = Path.cwd().resolve()
        if folder.resolve() == here or folder.resolve() in here.parents:
            raise RunFolderError(f"{folder}: is the current folder or one of its parents; "
                                 "--force will not replace it (run from elsewhere)")
        if not _is_run_folder(folder):
            raise RunFolderError(f"{folder}: not a run folder (no {MANIFEST_FILE}); --force only "
                                 "replaces run folders, remove this one yourself")


def _move_aside(folder: Path) -> Path:
    """Move the old run's files into ``DIR/.replaced`` (an earlier, killed ``--force`` may have
    left one there: that old run is the one being replaced)."""
    aside = folder / REPLACED_FOLDER
    if aside.exists():
        for entry in folder.iterdir():
            if entry.name not in (LOCK_FILE, REPLACED_FOLDER):
                shutil.rmtree(entry) if entry.is_dir() and not entry.is_symlink() else entry.unlink()
    else:
        staging = folder / (REPLACED_FOLDER + ".new")
        staging.mkdir()
        for entry in list(folder.iterdir()):
            if entry.name not in (LOCK_FILE, staging.name):
                os.replace(entry, staging / entry.name)
        os.replace(staging, aside)
    return aside


def _prepare(folder: Path, protocol: Protocol, plan: Plan, resume: bool, force: bool,
             columns: list[str]) -> tuple[list[dict[str, str]], dict[str, Any]]:
    """Make ``folder`` ready (its lock held by the caller); returns the rows already done and
    the manifest to update."""
    _refuse(folder, resume, force)  # again, under the lock
    if _occupied(folder) and resume:
        if not (folder / MANIFEST_FILE).is_file() and (folder / REPLACED_FOLDER).is_dir():
            raise RunFolderError(f"{folder}: a --force was interrupted before the new run began; "
                                 f"the old run is in {folder / REPLACED_FOLDER}: run with --force "
                                 "again, or move it back")
        return _check_resumable(folder, protocol, plan, columns)
    aside = _move_aside(folder) if _occupied(folder) and force else None
    folder.mkdir(parents=True, exist_ok=True)
    spec = protocol.spec
    manifest = {
        "study": spec.study, "protocol": Path(protocol.file).name,
        "protocol_sha256": protocol.sha256, "seed": spec.seed,
        "participants": spec.participants.count, "overrides": list(protocol.overrides),
        "trials_planned": len(plan.trials), "versions": _versions(), "status": "running",
        "runs": [],
    }
    if protocol.inputs:  # files the protocol names: where they were, what they held
        manifest["inputs"] = {"base": protocol.base, "files": dict(protocol.inputs)}
    atomic_write(folder / PROTOCOL_FILE, protocol.text)
    atomic_write(folder / PLAN_FILE, plan_csv(plan))
    atomic_write(folder / TRIALS_FILE, csv_line({c: c for c in columns}, columns))
    atomic_write(folder / MANIFEST_FILE, json.dumps(manifest, indent=2) + "\n")
    if aside is not None:  # the new run is on disk: the old one can go
        shutil.rmtree(aside)
    return [], manifest


def _check_resumable(folder: Path, protocol: Protocol, plan: Plan,
                     columns: list[str]) -> tuple[list[dict[str, str]], dict[str, Any]]:
    try:
        manifest = json.loads((folder / MANIFEST_FILE).read_text(encoding="utf-8"))
        copied = (folder / PROTOCOL_FILE).read_text(encoding="utf-8")
        planned = (folder / PLAN_FILE).read_text(encoding="utf-8")
    except (OSError, ValueError) as exc:
        raise RunFolderError(f"{folder}: not a resumable run folder ({exc})") from None
    if copied != protocol.text:
        raise RunFolderError(f"{folder}: protocol.yaml differs from {protocol.file}; resume "
                             "with the protocol the run started with")
    spec = protocol.spec
    now = {"seed": spec.seed, "participants": spec.participants.count,
           "overrides": list(protocol.overrides), "study version": __version__,
           "inputs": dict(protocol.inputs) or None}
    before = {"seed": manifest.get("seed"), "participants": manifest.get("participants"),
              "overrides": manifest.get("overrides"),
              "study version": manifest.get("versions", {}).get("study"),
              "inputs": (manifest.get("inputs") or {}).get("files")}
    changed = [f"{name} ({before[name]!r} then, {now[name]!r} now)" for name in now
               if before[name] != now[name] and name != "inputs"]
    if before["inputs"] != now["inputs"]:
        then, today = before["inputs"] or {}, now["inputs"] or {}
        files = sorted(f for f in {*then, *today} if then.get(f) != today.get(f))
        state = {f: "is new" if f not in then else "is gone" if f not in today else "differs"
                 for f in files}
        changed.append("inputs (the files the protocol reads: "
                       + ", ".join(f"{f} {state[f]}" for f in files[:3]) + ")")
    if changed:
        raise RunFolderError(f"{folder}: resume with what the run started with; changed: "
                             + "; ".join(changed))
    if planned != plan_csv(plan):
        raise RunFolderError(f"{folder}: plan.csv differs from the plan of this protocol with "
                             "these options (--participants, --seed, --set must be as before: "
                             f"{manifest.get('participants')} participants, seed "
                             f"{manifest.get('seed')}, overrides {manifest.get('overrides')})")
    trials = folder / TRIALS_FILE
    rows = read_trial_rows(trials, columns) if trials.exists() else []
    if not trials.exists():
        atomic_write(trials, csv_line({c: c for c in columns}, columns))
    return rows, manifest


def _jobs(protocol: Protocol, plan: Plan, folder: Path, rows: list[dict[str, str]]
          ) -> tuple[list[SessionJob], int, list[str]]:
    """Sessions that still have work, how many trials are already done, and what was repaired
    (a session whose recording lacks finished trials is rebuilt, see :func:`_rebuild`)."""
    done_keys = {(r["participant"], r["session"], r["trial"]): r for r in rows}
    sessions: dict[tuple[str, int], list] = {}
    for t in plan.trials:
        sessions.setdefault((t.participant, t.session), []).append(t)
    jobs, already, repaired = [], 0, []
    for trials in sessions.values():
        done, done_ns, reference, finished = 0, 0, None, []
        for t in trials:
            row = done_keys.get((t.participant, str(t.session), str(t.trial)))
            if row is None:
                break
            params = protocol.reference_params() if t.kind == "real" else protocol.trial_params(t.condition)
            done_ns += int(row["samples"]) * params.controller.period_ns
            done += 1
            finished.append(row)
            reference = ({m: float(row[m]) if row[m] else float("nan") for m in protocol.measures}
                         if t.kind == "real" else None)
        already += done
        path = recording_path(folder, trials[0])
        problem = (_recording_problem(path, trials[:done], finished, protocol.task.state_topic)
                   if done else None)
        if problem is not None:
            repaired.append(_rebuild(folder, path, problem, done))
            jobs.append(SessionJob(protocol, tuple(trials), 0, 0, folder, None,
                                   expected=tuple(finished)))
            continue
        if done == len(trials) and path.exists() and is_complete(path):
            continue
        jobs.append(SessionJob(protocol, tuple(trials), done, done_ns, folder, reference))
    return jobs, already, repaired


def _recording_problem(path: Path, trials: list, rows: list[dict[str, str]],
                       state_topic: str) -> str | None:
    """What a session's recording (or the ``.interrupted`` copy a crash during its repair left)
    lacks of the trials ``trials.csv`` has finished: each needs its ``trial_end`` event and as
    many state messages as its row's ``samples``. None when it holds them all."""
    interrupted = path.with_name(path.name + ".interrupted")
    source = path if path.exists() else interrupted
    numbers = [t.trial for t in trials]
    span = f"trials {numbers[0]}-{numbers[-1]}" if len(numbers) > 1 else f"trial {numbers[0]}"
    if not source.exists():
        return f"is missing, but trials.csv has finished {span} of its session"
    try:
        topics = read_topics(source, allow_incomplete=True, topics=[EVENTS_TOPIC, state_topic])
    except RecordingError as exc:
        return f"cannot be read ({exc})"
    events, state = topics.get(EVENTS_TOPIC), topics.get(state_topic)
    ended = set() if events is None else set(events.loc[events["event"] == "trial_end", "trial"])
    counts = {} if state is None else state["trial"].value_counts().to_dict()
    lost = [t for t, row in zip(numbers, rows)
            if t not in ended or counts.get(t, 0) != int(row["samples"])]
    if lost:
        shown = ", ".join(map(str, lost[:10])) + (" ..." if len(lost) > 10 else "")
        return f"lacks messages of trial(s) {shown}, which trials.csv has finished"
    return None


def _rebuild(folder: Path, path: Path, problem: str, finished: int) -> str:
    """Move a damaged recording aside (never deleted: ``NAME.damaged``, numbered if taken) so
    that its session is simulated again from its first trial; returns what was done, in words."""
    kept = []
    for damaged in (path, path.with_name(path.name + ".interrupted")):
        if damaged.exists():
            target, n = damaged.with_name(damaged.name + ".damaged"), 1
            while target.exists():
                target, n = damaged.with_name(f"{damaged.name}.damaged-{n}"), n + 1
            os.replace(damaged, target)
            kept.append(target.name)
    where = path.relative_to(folder)
    note = f"; the damaged file is kept as {', '.join(kept)}" if kept else ""
    return (f"{where} {problem}: rebuilding it by simulating the session's {finished} finished "
            f"trial(s) again, which must give their trials.csv rows again{note}")


def run_study(protocol: Protocol, plan: Plan, folder: str | Path, *, resume: bool = False,
              force: bool = False, jobs: int = 1, dask: str | None = None,
              progress: Callable[[int, int], None] | None = None,
              notice: Callable[[str], None] | None = None) -> RunSummary:
    """Run every planned trial that has no row yet.

    Parameters
    ----------
    protocol, plan : Protocol, Plan
        What to run.
    folder : str or pathlib.Path
        The run folder; must be empty or absent unless ``resume`` or ``force``.
    resume : bool
        Continue an interrupted run in ``folder`` (same protocol, same plan).
    force : bool
        Replace the run in ``folder``.
    jobs : int
        Worker processes that simulate the trials, pieces of a session at a time (results do
        not depend on it); this process records them.
    dask : str, optional
        Address of a dask scheduler whose workers simulate the trials instead, in the same
        pieces (they need this package, not ``folder``); this process records them.
    progress : callable, optional
        Called as ``progress(finished, planned)`` after each trial.
    notice : callable, optional
        Called with a sentence for each thing a resume repairs (a session's recording that lost
        finished trials is rebuilt); the manifest's run record lists them too.

    Raises
    ------
    RunFolderError
        When ``folder`` cannot be used as asked (nothing is changed then).
    """
    check_workers(jobs, dask)
    folder = Path(folder)
    _refuse(folder, resume, force)
    with RunLock(folder):
        return _run_locked(protocol, plan, folder, resume, force, jobs, dask, progress, notice)


def _run_locked(protocol: Protocol, plan: Plan, folder: Path, resume: bool, force: bool,
                jobs: int, dask: str | None, progress: Callable[[int, int], None] | None,
                notice: Callable[[str], None] | None) -> RunSummary:
    """:func:`run_study` with the run folder's lock held."""
    columns = trial_columns(protocol)
    rows, manifest = _prepare(folder, protocol, plan, resume, force, columns)
    work, already, repaired = _jobs(protocol, plan, folder, rows)
    run_record = {"started_utc": _now(), "resumed": bool(rows) or resume, "jobs": jobs}
    if repaired:
        run_record["repaired"] = repaired
    for text in repaired:
        if notice is not None:
            notice(text)
    manifest["status"] = "running"
    manifest["runs"].append(run_record)
    atomic_write(folder / MANIFEST_FILE, json.dumps(manifest, indent=2) + "\n")

    finished = already
    total = len(plan.trials)
    all_rows = list(rows)
    if progress is not None:
        progress(finished, total)
    trials_csv = open(folder / TRIALS_FILE, "a", encoding="utf-8", newline="")

    def record(row: dict[str, str]) -> None:
        nonlocal finished
        trials_csv.write(csv_line(row, columns))
        trials_csv.flush()
        os.fsync(trials_csv.fileno())
        all_rows.append(row)
        finished += 1
        if progress is not None:
            progress(finished, total)

    try:
        pieces = _pieces(work)
        if dask is not None:
            _run_dask(work, pieces, dask, record)
        elif jobs == 1 or len(pieces) <= 1:
            for job in work:
                run_session(job, record)
        else:
            _run_parallel(work, pieces, jobs, record)
    except BaseException as exc:
        trials_csv.close()
        # a failure of the machine (disk full, read-only, permission) or of the code is
        # "failed"; a kill, Ctrl-C or SIGTERM is "interrupted": --resume finishes either
        failed = not isinstance(exc, (KeyboardInterrupt, SystemExit, RunTerminated))
        manifest["status"] = "failed" if failed else "interrupted"
        run_record["stopped_utc"] = _now()
        if failed:
            run_record["error"] = f"{type(exc).__name__}: {exc}"
        try:
            atomic_write(folder / MANIFEST_FILE, json.dumps(manifest, indent=2) + "\n")
        except OSError:  # the disk that failed the run may refuse the manifest too
            pass
        raise
    trials_csv.close()

    order = {(t.participant, str(t.session), str(t.trial)): i for i, t in enumerate(plan.trials)}
    all_rows.sort(key=lambda r: order[(r["participant"], r["session"], r["trial"])])
    text = csv_line({c: c for c in columns}, columns) + "".join(csv_line(r, columns) for r in all_rows)
    atomic_write(folder / TRIALS_FILE, text)
    unstable = sum(r["status"] == "unstable" for r in all_rows)
    judged = protocol.task.judged(all_rows)
    manifest["status"] = "complete"
    manifest["trials_finished"] = len(all_rows)
    manifest["trials_unstable"] = unstable
    if judged is not None:
        manifest["trials_judged"] = judged
    run_record["finished_utc"] = _now()
    atomic_write(folder / MANIFEST_FILE, json.dumps(manifest, indent=2) + "\n")
    return RunSummary(folder, total, already, finished - already, unstable, judged)


def _run_parallel(work: list[SessionJob], pieces: list[tuple[SessionJob, int, int]], jobs: int,
                  record: Callable[[dict[str, str]], None]) -> None:
    """Run the sessions with their trials simulated in ``jobs`` worker processes and recorded
    here (:func:`_record_pieces`)."""
    task = work[0].protocol.task
    preload = (__name__, (task.simulate_batch or task.simulate).partition(":")[0])
    with worker_pool(jobs, *preload) as pool:
        _record_pieces(work, pieces, lambda piece: pool.submit(simulate_piece, *piece), jobs + 1,
                       record)


def _run_dask(work: list[SessionJob], pieces: list[tuple[SessionJob, int, int]], address: str,
              record: Callable[[dict[str, str]], None]) -> None:
    """Run the sessions with their trials simulated on the dask cluster at ``address`` and
    recorded here (:func:`_record_pieces`): the cluster's workers need the package, not the
    run folder."""
    with dask_client(address) as client:
        window = sum(client.nthreads().values()) + 1
        _record_pieces(work, pieces,
                       lambda piece: client.submit(simulate_piece, *piece, pure=False), window,
                       record)


def _pieces(work: list[SessionJob]) -> list[tuple[SessionJob, int, int]]:
    """Every session's pieces (:func:`~study.run.session.session_pieces`), in recording order."""
    return [(job, start, stop) for job in work for start, stop in session_pieces(job)]


def _record_pieces(work: list[SessionJob], pieces: list[tuple[SessionJob, int, int]],
                   submit: Callable[[tuple], Any], window: int,
                   record: Callable[[dict[str, str]], None]) -> None:
    """Record the sessions here, session after session, as :func:`run_session` records them in
    one process, their trials simulated elsewhere: ``submit(piece)`` starts
    :func:`~study.run.session.simulate_piece` on a piece of ``pieces`` (:func:`_pieces`) and
    returns its future.

    The work is cut finer than a session, at the grain a session simulates its trials in
    lockstep (:func:`~study.run.session.session_pieces`: :data:`~study.run.session.BATCH_TRIALS`
    trials, one more
    where a real trial would end a piece): a study of one participant uses every worker. (Smaller
    pieces balance the workers' last pieces better, but each trial then shares its batch's
    per-tick cost with fewer others: the friction study of 1 to 8 participants took about a
    second longer with pieces of a quarter of a session, in one run of
    ``benchmarks/study_throughput.py``'s growth table, measured once.) Pieces are submitted in
    the order they are recorded, at most ``window`` of them submitted and not yet recorded, so
    ``window - 1`` are simulated ahead of the one being recorded (which bounds the results held
    in memory: a piece of the friction study pickled to 19 MB, measured once); only this
    process writes into the run folder."""
    ahead: deque = deque()  # (piece, future), in recording order
    todo = iter(pieces)

    def top_up() -> None:
        for piece in islice(todo, max(0, window - len(ahead))):
            ahead.append((piece, submit(piece)))

    def results(job: SessionJob) -> Iterator[TrialResult]:
        top_up()
        while ahead and ahead[0][0][0] is job:
            _, future = ahead.popleft()
            while not future.done():  # (polled: signals stay responsive)
                time.sleep(0.01)
            yield from future.result()
            top_up()

    try:
        for job in work:
            run_session(job, record, results(job))
    except BaseException:
        for _, future in ahead:
            future.cancel()
        raise
