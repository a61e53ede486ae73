"""Transparency read back from recordings: the ``G_T`` of each recorded trial of a run folder
or of one session's MCAP file (``study lab transparency``).

A trial qualifies when its state topic holds the desired and the measured force
(``desired_force_n``, ``measured_force_n``: task ``transparency_chirp``). The band the chirp
excites is taken from the run's protocol (``task.start_hz`` and ``task.end_hz`` of the trial's
condition) when the recording lies in a run folder, or given by the caller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from study.errors import StudyError
from study.stability.transparency import TransparencyEstimate, estimate_transparency

__all__ = ["RecordedTrial", "SkippedTrial", "recordings_of", "recorded_transparency",
           "condition_means", "DESIRED", "MEASURED"]

DESIRED = "desired_force_n"
MEASURED = "measured_force_n"
EVENTS = "/trial/events"


@dataclass(frozen=True)
class RecordedTrial:
    """The transparency of one recorded trial."""

    recording: Path
    participant: str
    trial: int
    condition: str
    rate_hz: float
    estimate: TransparencyEstimate

    def row(self) -> dict[str, object]:
        """The trial's numbers for a table or ``--json``."""
        e = self.estimate
        return {"recording": str(self.recording), "participant": self.participant,
                "trial": self.trial, "condition": self.condition,
                "bandwidth_hz": e.bandwidth_hz, "left_by": e.direction or "band top",
                "gain_db_at_10hz": e.gain_db(10.0), "gain_db_at_30hz": e.gain_db(30.0),
                "band_low_hz": e.band_hz[0], "band_high_hz": e.band_hz[1]}


@dataclass(frozen=True)
class SkippedTrial:
    """A recorded trial that gave no estimate, and why."""

    recording: Path
    participant: str
    trial: int
    condition: str
    reason: str


def recordings_of(path: str | Path) -> tuple[list[Path], Path | None]:
    """The session recordings of a run folder (sorted) or the one MCAP file given, and the run
    folder they belong to (None for a file outside one)."""
    path = Path(path)
    if path.is_dir():
        files = sorted(path.glob("sub-*/sub-*_ses-*.mcap"))
        if not files:
            raise StudyError(f"{path}: no session recordings (sub-*/sub-*_ses-*.mcap): not a "
                             "run folder, or a run that recorded nothing yet")
        return files, path
    if not path.is_file():
        raise StudyError(f"{path}: no such file or run folder")
    folder = path.parent.parent
    return [path], folder if (folder / "protocol.yaml").is_file() else None


def _chirp_bands(folder: Path) -> dict[str, tuple[float, float]]:
    """``condition -> (start_hz, end_hz)`` of a run folder's protocol."""
    from study.run.folder import load_run_protocol

    protocol = load_run_protocol(folder)
    bands = {}
    for condition in protocol.conditions:
        task = protocol.trial_params(condition).task
        if not (hasattr(task, "start_hz") and hasattr(task, "end_hz")):
            raise StudyError(f"{folder}: task {protocol.task.name} records no chirp: "
                             "transparency needs task transparency_chirp")
        bands[condition.name] = (float(task.start_hz), float(task.end_hz))
    return bands


def recorded_transparency(path: str | Path, *, band_hz: tuple[float, float] | None = None,
                          trial: int | None = None, resolution_hz: float = 1.0,
                          skipped: list[SkippedTrial] | None = None) -> list[RecordedTrial]:
    """``G_T`` of every qualifying trial of a run folder or MCAP file (or only trial number
    ``trial`` of each recording), in recording and trial order. A trial that did not end ``ok``
    (an unstable one stops early) or is too short to estimate is left out, and appended to
    ``skipped`` with the reason when a list is given.

    Raises
    ------
    study.errors.StudyError
        A path that is neither, a recording that cannot be read or has no desired and measured
        force, no band (a file outside a run folder without ``band_hz``), no such trial.
    """
    from study.recording import read_topics
    from study.recording.reader import RecordingError

    files, folder = recordings_of(path)
    bands = _chirp_bands(folder) if folder is not None and band_hz is None else {}
    if band_hz is None and not bands:
        raise StudyError(f"{path}: the recording lies outside a run folder: give the chirp's "
                         "band (--band LOW HIGH, Hz)")
    out: list[RecordedTrial] = []
    for file in files:
        try:
            frames = read_topics(file)
        except RecordingError as exc:
            raise StudyError(str(exc)) from None
        topic = next((name for name, frame in frames.items()
                      if DESIRED in frame.columns and MEASURED in frame.columns), None)
        if topic is None:
            fields = "; ".join(f"{name}: {', '.join(c for c in frame.columns if c not in ('log_time_ns', 'trial', 't'))}"
                               for name, frame in frames.items() if "trial" in frame.columns
                               and name != EVENTS)
            raise StudyError(f"{file}: no state topic records {DESIRED} and {MEASURED} "
                             f"({fields or 'no state topics'}): transparency needs a recording "
                             "of task transparency_chirp")
        state = frames[topic]
        events = frames.get(EVENTS)
        starts = ({} if events is None else
                  {int(r.trial): r for r in events.itertuples() if r.event == "trial_start"})
        ends = ({} if events is None else
                {int(r.trial): r for r in events.itertuples() if r.event == "trial_end"})
        numbers = sorted(int(t) for t in state["trial"].unique())
        if trial is not None:
            if trial not in numbers:
                raise StudyError(f"{file}: no trial {trial} (trials: "
                                 f"{', '.join(map(str, numbers)) or 'none'})")
            numbers = [trial]
        for number in numbers:
            rows = state[state["trial"] == number]
            t = rows["t"].to_numpy(dtype=float)
            if len(t) < 3:
                continue
            rate = 1.0 / float(np.median(np.diff(t)))
            start = starts.get(number)
            condition = str(start.condition) if start is not None else ""
            participant = str(start.participant) if start is not None else file.parent.name
            band = band_hz if band_hz is not None else bands.get(condition)
            if band is None:
                raise StudyError(f"{file}: trial {number}'s condition {condition!r} is not in "
                                 "the run's protocol")
            end = ends.get(number)
            status = str(end.status) if end is not None else "unfinished"

            def skip(reason: str) -> None:
                if skipped is not None:
                    skipped.append(SkippedTrial(file, participant, number, condition, reason))

            if status != "ok":
                skip(f"status {status}")
                continue
            d, m = rows[DESIRED].to_numpy(float), rows[MEASURED].to_numpy(float)
            try:
                estimate = estimate_transparency(d, m, round(rate, 6), band_hz=band,
                                                 resolution_hz=resolution_hz)
            except StudyError as exc:  # too short, not finite: this trial only
                skip(str(exc))
                continue
            out.append(RecordedTrial(file, participant, number, condition, rate, estimate))
    return out


def condition_means(trials: list[RecordedTrial]) -> dict[str, TransparencyEstimate]:
    """One curve per condition, labelled ``"condition (n=K)"``, for a figure: the mean over its
    trials of ``|G_T|`` in dB and of the unwrapped phase, the mean coherence, and as its
    ``bandwidth_hz`` the mean of the trials' bandwidths (the mean curve's own crossover would
    differ where the trials' resonances lie apart). If any trial's bandwidth is only a lower
    bound (its reading stopped at an untrusted bin), so is the mean: ``direction`` is then
    ``"coherence"``."""
    from dataclasses import replace

    by: dict[str, list[TransparencyEstimate]] = {}
    for t in trials:
        by.setdefault(t.condition or t.recording.name, []).append(t.estimate)
    out = {}
    for label, estimates in by.items():
        first = estimates[0]
        magnitude_db = np.mean([e.magnitude_db for e in estimates], axis=0)
        phase = np.radians(np.mean([e.phase_deg for e in estimates], axis=0))
        response = 10.0 ** (magnitude_db / 20.0) * np.exp(1j * phase)
        coherence = np.mean([e.coherence for e in estimates], axis=0)
        bandwidths = [e.bandwidth_hz for e in estimates if np.isfinite(e.bandwidth_hz)]
        bound = any(e.direction == "coherence" for e in estimates)
        out[f"{label} (n={len(estimates)})"] = replace(
            first, response=response, coherence=coherence,
            bandwidth_hz=float(np.mean(bandwidths)) if bandwidths else math.nan,
            within_band=all(e.within_band for e in estimates),
            direction="coherence" if bound else "")
    return out
