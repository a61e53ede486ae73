"""A logged trial laid onto a task: the hand's motion and force in the task's coordinates, in the
trial's time.

The task's coordinates are its own: one axis for a 1-DOF task (along the device's travel), or
three for a task in a vertical plane (along the path from start to target, up, and the plane's
normal). Positions are displacements from the task's start; the logged force keeps its size
(only turned into the task's axes).

Two ways to lay a log onto a task (:class:`~study.people_logs.config.LogMapping`):

* ``as_logged``: the log's axes project onto the task's as they stand (:attr:`TaskFrame.axes_of_log`),
  time from the logged trial's first sample;
* ``chord``: the movement, from its onset to its offset (speed at a fraction of its peak), is
  turned so that its chord lies along the task's start -> target and scaled to it; the plane
  through the chord and the point of the path farthest from it becomes the task's vertical
  plane, that point upward, its rise scaled to the task's via point; the trial starts
  ``lead_s`` before the onset, and the hand holds still after the offset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from study.errors import LogError
from study.people_logs.config import LogMapping
from study.people_logs.signal import clean_trial, movement_landmarks
from study.people_logs.trials import LoggedTrial

__all__ = ["TaskFrame", "Replay", "lay_onto", "SETTLE_S", "alignment",
           "settled_movement_time"]

_MIN_CHORD_M = 1e-3


class TaskFrame(NamedTuple):
    """The geometry of a task that a logged movement is laid onto."""

    task: str
    """The task's name (a recording of the same task replays ``as_logged`` by default)."""
    axes: int
    """Number of task coordinates: 1 (along the travel) or 3 (along, up, normal)."""
    chord_m: float
    """Signed distance from the start to the target along the first axis, m."""
    lift_m: float | None
    """Height of the via point above the chord, m (None: a task without one)."""
    axes_of_log: np.ndarray
    """``as_logged``: the task's axes in the log's (task axes x log axes)."""


@dataclass(frozen=True)
class Replay:
    """One logged trial in a task's coordinates (displacements from the start), on a uniform
    time base from the trial's start.

    Attributes
    ----------
    time_s : numpy.ndarray
        Sample times from the trial's start, s (uniform).
    position_m, velocity_m_s, acceleration_m_s2 : numpy.ndarray
        Displacement from the start, its velocity and acceleration, samples x task axes.
    force_n : numpy.ndarray or None
        The hand's force on the handle, samples x task axes, N; None if not logged.
    movement_time_s : float
        The movement's end in trial time, s; with ``holds`` the hand holds still after it.
    holds : bool
        Whether the position holds after the movement (``chord``) or follows the log to its
        end (``as_logged``).
    """

    time_s: np.ndarray
    position_m: np.ndarray
    velocity_m_s: np.ndarray
    acceleration_m_s2: np.ndarray
    force_n: np.ndarray | None
    movement_time_s: float
    holds: bool

    @property
    def period_s(self) -> float:
        """The sample period of the time base, s."""
        return float(self.time_s[1] - self.time_s[0])

    @property
    def end_s(self) -> float:
        """The last logged time, s."""
        return float(self.time_s[-1])

    @property
    def offset_s(self) -> float:
        """Where the logged motion stops being followed, s: the movement's offset (``holds``),
        else the log's end."""
        return min(self.movement_time_s, self.end_s) if self.holds else self.end_s

    def motion(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Displacement, velocity and acceleration at times ``t_s`` (samples x task axes).

        Before the start the hand is at the start. After :attr:`offset_s` the hand comes to
        rest over :data:`SETTLE_S` along the quintic that continues the logged position,
        velocity and acceleration there and ends still (at the point its velocity carries it
        to, ``p + v SETTLE_S / 2``), then holds (so that no step of velocity jolts the hand).
        """
        t = np.asarray(t_s, dtype=float)
        stop = self.offset_s
        clamped = np.clip(t, self.time_s[0], stop)
        out = [np.column_stack([np.interp(clamped, self.time_s, series[:, a])
                                for a in range(series.shape[1])])
               for series in (self.position_m, self.velocity_m_s, self.acceleration_m_s2)]
        after = t > stop
        if after.any():
            p0, v0, a0 = (np.array([np.interp(stop, self.time_s, s[:, a])
                                    for a in range(s.shape[1])])
                          for s in (self.position_m, self.velocity_m_s, self.acceleration_m_s2))
            out_p, out_v, out_a = _settle(p0, v0, a0, np.minimum(t[after] - stop, SETTLE_S))
            out[0][after], out[1][after], out[2][after] = out_p, out_v, out_a
        return out[0], out[1], out[2]

    def force(self, t_s: np.ndarray, *, hold: bool = False) -> np.ndarray:
        """The logged force at times ``t_s`` (samples x task axes), N: linearly interpolated,
        or with ``hold`` held from each logged sample to the next (a recorded force is each
        period's mean: held, it gives every period its logged mean again); after
        :attr:`offset_s` (the movement's end, ``holds``) or the log's end it keeps the value
        it had there (the hand holds still, pushing as it did when it stopped).

        Raises
        ------
        ValueError
            If the log has no force.
        """
        if self.force_n is None:
            raise ValueError("the log has no force")
        t = np.minimum(np.asarray(t_s, dtype=float), self.offset_s)
        if hold:
            k = np.clip(np.searchsorted(self.time_s, t + 1e-9, side="right") - 1, 0,
                        self.time_s.size - 1)
            return self.force_n[k]
        return np.column_stack([np.interp(t, self.time_s, self.force_n[:, a])
                                for a in range(self.force_n.shape[1])])


SETTLE_S = 0.1
"""Time over which a replayed hand comes to rest after the logged motion it follows ends, s."""


def _settle(p0: np.ndarray, v0: np.ndarray, a0: np.ndarray,
            tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The quintic from ``(p0, v0, a0)`` to rest at ``p0 + v0 T / 2`` over ``T = SETTLE_S``, at
    the times ``tau`` after its start (rows), per axis (columns)."""
    T = SETTLE_S
    h = 0.5 * v0 * T
    c3 = (20.0 * h - 12.0 * v0 * T - 3.0 * a0 * T ** 2) / (2.0 * T ** 3)
    c4 = (-30.0 * h + 16.0 * v0 * T + 3.0 * a0 * T ** 2) / (2.0 * T ** 4)
    c5 = (12.0 * h - 6.0 * v0 * T - a0 * T ** 2) / (2.0 * T ** 5)
    x = tau[:, None]
    p = p0 + v0 * x + 0.5 * a0 * x ** 2 + c3 * x ** 3 + c4 * x ** 4 + c5 * x ** 5
    v = v0 + a0 * x + 3.0 * c3 * x ** 2 + 4.0 * c4 * x ** 3 + 5.0 * c5 * x ** 4
    a = a0 + 6.0 * c3 * x + 12.0 * c4 * x ** 2 + 20.0 * c5 * x ** 3
    return p, v, a


def alignment(trial: LoggedTrial, frame: TaskFrame, mapping: LogMapping) -> str:
    """``as_logged`` or ``chord``: the mapping's, or for ``auto`` ``as_logged`` for a recording
    of the frame's task and ``chord`` otherwise."""
    if mapping.align != "auto":
        return mapping.align
    return "as_logged" if trial.task == frame.task else "chord"


def lay_onto(trial: LoggedTrial, frame: TaskFrame, mapping: LogMapping, where: str) -> Replay:
    """The replay of ``trial`` in ``frame`` (see the module's docstring).

    Parameters
    ----------
    trial : LoggedTrial
        As read from its log.
    frame : TaskFrame
        The task's geometry.
    mapping : LogMapping
        How to lay it onto the task.
    where : str
        Names the trial in error messages (file and trial).

    Raises
    ------
    LogError
        Gaps too long to bridge, too few samples, a movement that does not come to rest, a
        chord too short, a path with no rise where the task needs one, or a log whose axes do
        not fit ``as_logged``.
    """
    align = alignment(trial, frame, mapping)
    clean = clean_trial(trial, mapping, where)
    where = clean.where
    time, position, force = clean.time_s, clean.position_m, clean.force_n
    velocity, acceleration = clean.velocity_m_s, clean.acceleration_m_s2
    d = position.shape[1]
    speed = np.sqrt(np.einsum("ij,ij->i", velocity, velocity))

    if align == "as_logged":
        axes = np.asarray(frame.axes_of_log, dtype=float)
        if axes.shape[1] != d:
            raise LogError(f"{where}: mapping.align as_logged needs {axes.shape[1]} position "
                           f"axes for task {frame.task}, the log has {d} (use align: chord)")
        if trial.movement_time_s is not None:
            movement = trial.movement_time_s
        else:
            movement = movement_landmarks(time, speed, mapping.onset_threshold, where)[1] - time[0]
        return Replay(
            time_s=time - time[0], position_m=(position - position[0]) @ axes.T,
            velocity_m_s=velocity @ axes.T, acceleration_m_s2=acceleration @ axes.T,
            force_n=None if force is None else force @ axes.T,
            movement_time_s=float(movement), holds=False)

    onset, offset = movement_landmarks(time, speed, mapping.onset_threshold, where)
    start_t = max(onset - mapping.lead_s, float(time[0]))
    keep = time >= start_t - 1e-12
    time, position, velocity, acceleration = (a[keep] for a in (time, position, velocity,
                                                                 acceleration))
    force = None if force is None else force[keep]
    p0 = np.array([np.interp(onset, time, position[:, a]) for a in range(d)])
    p1 = np.array([np.interp(offset, time, position[:, a]) for a in range(d)])
    chord = p1 - p0
    length = float(np.linalg.norm(chord))
    if length < _MIN_CHORD_M:
        raise LogError(f"{where}: the movement's chord is {length * 1e3:.2f} mm long: nothing to "
                       "lay onto the task's path")
    e1 = chord / length
    scale = abs(frame.chord_m) / length if mapping.scale == "auto" else float(mapping.scale)
    direction = math.copysign(1.0, frame.chord_m) if frame.chord_m else 1.0
    rel = position - position[0]
    rel_start = p0 - position[0]
    basis = [e1 * direction]
    scales = [scale]
    if frame.axes == 3:
        moving = (time >= onset) & (time <= offset)
        along = (position - p0) @ e1
        across = (position - p0) - np.outer(along, e1)
        size = np.sqrt(np.einsum("ij,ij->i", across, across))
        far = int(np.argmax(np.where(moving, size, -1.0)))
        if frame.lift_m is not None and mapping.lift_scale == "auto" and size[far] < 1e-4:
            raise LogError(f"{where}: the logged path does not rise from its chord (at most "
                           f"{size[far] * 1e3:.2f} mm): set mapping.lift_scale")
        if size[far] >= 1e-4:
            e2 = across[far] / size[far]
        elif d == 1:  # a 1-D log has no direction across its chord: it does not rise
            e2 = np.zeros(d)
        else:  # a straight movement: any direction across the chord (it does not rise)
            e2 = np.zeros(d)
            e2[int(np.argmin(np.abs(e1)))] = 1.0
            e2 -= (e2 @ e1) * e1
            e2 /= np.linalg.norm(e2)
        if mapping.lift_scale == "auto":
            lift = 0.0 if frame.lift_m is None else frame.lift_m / float(size[far])
        elif mapping.lift_scale == "same":
            lift = scale
        else:
            lift = float(mapping.lift_scale)
        e3 = np.cross(np.pad(e1, (0, 3 - d)), np.pad(e2, (0, 3 - d)))[:d] if d >= 2 else np.zeros(d)
        basis += [e2, e3]
        scales += [lift, 0.0]
    turn = np.array(basis)  # task axes x log axes (unit rows)
    gain = np.array(scales)
    return Replay(
        time_s=time - start_t,
        position_m=((rel - rel_start) @ turn.T) * gain,
        velocity_m_s=(velocity @ turn.T) * gain,
        acceleration_m_s2=(acceleration @ turn.T) * gain,
        force_n=None if force is None else force @ turn.T,
        movement_time_s=float(offset - start_t), holds=True)


def settled_movement_time(replay: Replay) -> float:
    """The replayed movement's time including its settling to rest, s."""
    return replay.movement_time_s + (SETTLE_S if replay.holds else 0.0)
