"""Logged trials as read from a log, before they are laid onto a task."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

__all__ = ["LoggedTrial", "LoggedPerson"]


@dataclass(frozen=True)
class LoggedTrial:
    """One logged trial: the hand's (or handle's) motion, the hand's force where it was logged,
    and what the log says about the trial.

    Attributes
    ----------
    source : str
        The file it was read from.
    trial : int
        The trial's number in the log.
    time_s : numpy.ndarray
        Time of each sample from the trial's first sample, s (increasing; lost samples already
        removed).
    position_m : numpy.ndarray
        Position per sample, m, shape (samples, axes) in the log's axes; NaN where the sensor
        lost it.
    force_n : numpy.ndarray or None
        Force of the hand on the handle per sample, N, in the same axes; None if not logged.
    ratings : dict
        Question -> answer given after the trial (empty if the log has none).
    condition : str
        The condition label the log gives the trial (empty if it gives none).
    kind : str
        ``virtual``, or ``real`` for a reference trial with the real object.
    movement_time_s : float or None
        The trial's movement time as the log states it (this platform's recordings), s.
    task : str or None
        The task it was recorded in (this platform's recordings), else None.
    velocity_m_s : numpy.ndarray or None
        Velocity per sample, m/s, where the log has it (this platform's recordings), else None.
    measures : dict
        The trial's summary measures, where the log has them (this platform's recordings).
    status : str
        How the trial ended, where the log says (``ok`` or ``time_limit``).
    """

    source: str
    trial: int
    time_s: np.ndarray
    position_m: np.ndarray
    force_n: np.ndarray | None
    ratings: Mapping[str, int] = field(default_factory=dict)
    condition: str = ""
    kind: str = "virtual"
    movement_time_s: float | None = None
    task: str | None = None
    velocity_m_s: np.ndarray | None = None
    measures: Mapping[str, float] = field(default_factory=dict)
    status: str = "ok"

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample, s."""
        return float(self.time_s[-1] - self.time_s[0]) if self.time_s.size else 0.0

    @property
    def recorded(self) -> bool:
        """Whether it comes from this platform's recording (exact, at a fixed rate)."""
        return self.task is not None


@dataclass(frozen=True)
class LoggedPerson:
    """Everything logged of one person, in the order it was logged.

    Attributes
    ----------
    name : str
        The person's identifier in the log.
    trials : tuple of LoggedTrial
        The usable trials (a recording's diverged trials are left out), in logged order.
    traits : dict
        Traits the log states (this platform's recordings store their participant's), else
        empty.
    """

    name: str
    trials: tuple[LoggedTrial, ...]
    traits: Mapping[str, float] = field(default_factory=dict)

    @property
    def sources(self) -> tuple[str, ...]:
        """The files its trials come from, in order."""
        return tuple(dict.fromkeys(t.source for t in self.trials))
