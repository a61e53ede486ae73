"""How a protocol declares logged participants (light: pydantic only).

``participants.logged`` names the logs (a file, or a folder of them), how the logged hand drives
the handle (``mode``), where the answers come from (``ratings``), how a CSV log's columns read
(``format``) and how a logged movement is laid onto the task (``mapping``). The first
participants of the study (``sub-01`` ...) are the logged ones, one per logged person, in the
order of the logs; the others are drawn from the population of ``participants.model``.
"""

from __future__ import annotations

from typing import Literal, Union

from pydantic import BaseModel, ConfigDict, Field

from study.quantities import NonNegative, Positive

__all__ = ["TIME_UNITS", "POSITION_UNITS", "FORCE_UNITS", "LogColumns", "LogFormat",
           "LogMapping", "LoggedParticipants"]

TIME_UNITS: dict[str, float] = {"s": 1.0, "ms": 1e-3, "us": 1e-6}
"""Units a log's time may be in, and their value in s."""
POSITION_UNITS: dict[str, float] = {"m": 1.0, "cm": 1e-2, "mm": 1e-3}
"""Units a log's positions may be in, and their value in m."""
FORCE_UNITS: dict[str, float] = {"N": 1.0, "mN": 1e-3}
"""Units a log's forces may be in, and their value in N."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class LogColumns(_Strict):
    """Which columns of a CSV log hold what (the names as in its header)."""

    time: str = Field(description="Time of each sample (within a trial, or through the file).")
    position: list[str] = Field(min_length=1, max_length=3, description=(
        "Position columns of the hand or handle: one for a 1-D log, or the log's x, y, z."))
    force: list[str] | None = Field(None, min_length=1, max_length=3, description=(
        "Force of the hand on the handle, one column per position column; null: no force."))
    participant: str | None = Field(None, description=(
        "Participant identifier; null: the file is one participant (named after the file)."))
    trial: str | None = Field(None, description=(
        "Trial number; null: the file is one trial."))
    condition: str | None = Field(None, description=(
        "The condition each trial ran in, as the protocol labels it (needed for logged "
        "answers: ratings: log); null: none."))
    dropout: str | None = Field(None, description=(
        "Column flagging samples the sensor lost (non-zero: lost), e.g. an occluded marker; "
        "such samples are bridged like missing values."))
    ratings: dict[str, str] = Field(default_factory=dict, description=(
        "Question -> column holding the participant's answer after the trial (one value per "
        "trial, repeated on its rows)."))


class LogFormat(_Strict):
    """How a CSV log reads. Without it, a CSV log follows the documented convention:
    ``time_s``, ``x_m`` (and ``y_m``, ``z_m``), ``force_x_n`` ..., optional ``participant``,
    ``trial``, ``condition`` and ``rating_<question>``, the unit in each name's suffix."""

    columns: LogColumns
    units: dict[Literal["time", "position", "force"], str] = Field(
        default_factory=dict, description=(
            "Unit of each quantity: time in s, ms or us; position in m, cm or mm; force in N or "
            "mN (default s, m and N)."))
    delimiter: str = Field(",", min_length=1, max_length=1, description=(
        "Field separator (a tab is written \"\\t\")."))


class LogMapping(_Strict):
    """How a logged movement is laid onto the task's start, via point and target.

    ``as_logged`` keeps the log's own coordinates (a recording of this platform for the same
    task, or a CSV in the task's axes): each trial replays from its first sample, displacements
    from the logged start added to the task's start. ``chord`` lays the logged reach along the
    task's path: the movement is found by its speed (onset and offset at ``onset_threshold`` of
    the peak speed), its chord (start to end of the movement) is turned onto the task's start ->
    target and scaled by ``scale``, the plane through the chord and the point farthest from it
    is turned into the task's vertical plane with that point upward (scaled by
    ``lift_scale``; a 1-D task keeps the component along the chord only), the trial starts
    ``lead_s`` before the onset, and after the offset the hand comes to rest and holds still
    (the logged force holds its value at the offset).

    Forces are turned into the task's axes, never scaled: with a ``scale`` other than 1 a
    position-driven replay's rebuilt command mixes scaled motion with the logged force.
    """

    align: Literal["auto", "as_logged", "chord"] = Field("auto", description=(
        "auto: as_logged for this platform's recordings of the protocol's task, chord "
        "otherwise."))
    scale: Union[Literal["auto"], Positive] = Field("auto", description=(
        "chord: factor from logged to task distances along the chord; auto: the task's "
        "start-to-target distance over the logged chord's length."))
    lift_scale: Union[Literal["auto", "same"], NonNegative] = Field("auto", description=(
        "chord, in a task with a via point: factor from the logged path's rise above its chord "
        "to the task's; auto: the task's via height over the logged largest rise; same: scale."))
    lead_s: NonNegative = Field(0.0, le=5.0, description=(
        "chord: time from the trial's start to the logged movement's onset, s."))
    onset_threshold: float = Field(0.05, gt=0.0, lt=0.5, description=(
        "chord: fraction of the peak speed that marks the movement's onset and offset "
        "(5 %: a common kinematic criterion)."))
    filter_hz: Positive | None = Field(None, description=(
        "Cut-off of the zero-phase low-pass applied before differentiating, Hz; default: 10 Hz "
        "for a CSV log (reaching is below 10 Hz), none for this platform's recordings "
        "(nothing to smooth)."))
    max_gap_s: Positive = Field(0.1, le=1.0, description=(
        "Longest run of lost or missing samples that is bridged by interpolation, s; a longer "
        "one is an error."))


class LoggedParticipants(_Strict):
    """Participants replayed from logs of real (or recorded) sessions."""

    source: str = Field(min_length=1, description=(
        "A log file (.mcap of this platform, or .csv) or a folder of them (searched "
        "recursively), relative to the protocol file."))
    mode: Literal["position", "force"] = Field("position", description=(
        "position: an active user, whose hand's equilibrium point is rebuilt from the logged "
        "motion (and force, where logged) through the hand's impedance, so that another "
        "controller meets the same motor command; force: a passive user, whose logged hand "
        "force is applied to the handle."))
    ratings: Literal["auto", "log", "model"] = Field("auto", description=(
        "log: the answers logged after each trial (the logged trial must be of the planned "
        "condition); model: answered by participants.model from the replayed trial's physics; "
        "auto: log when the logs hold answers to every question for trials of the planned "
        "conditions, else model."))
    format: LogFormat | None = Field(None, description=(
        "How a CSV log reads (default: the documented column convention)."))
    mapping: LogMapping = Field(default_factory=LogMapping)
    skip_unusable_trials: bool = Field(False, description=(
        "false: a logged trial that cannot be replayed (a gap too long to bridge, a movement "
        "that does not come to rest) is an error; true: it is left out, and study validate "
        "and study plan say which."))
