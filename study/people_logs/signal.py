"""Cleaning a logged motion before it is differentiated: lost samples bridged, a uniform time
base, a zero-phase low-pass, and the movement's onset and offset.

Motion capture loses markers (occlusion) and samples at a slightly irregular rate; differentiating
such a signal twice amplifies its noise by the square of the frequency. So a logged motion is
first bridged over its lost samples (linear interpolation, only over gaps no longer than a
bound), put on a uniform time base at its median sample period, and low-passed with a
second-order Butterworth filter run forwards and backwards (zero phase, no lag: Winter,
*Biomechanics and Motor Control of Human Movement*, 4th ed. 2009, ch. 3); reaching movements
have their power below about 10 Hz.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from study.errors import LogError

__all__ = ["bridge_gaps", "usable_part", "drop_glitches", "uniform_time", "low_pass",
           "movement_landmarks", "CleanTrial", "clean_trial", "CSV_FILTER_HZ",
           "minimum_jerk_fraction"]

CSV_FILTER_HZ = 10.0
"""Default low-pass cut-off for a CSV log, Hz: reaching has its power below ~10 Hz."""

GLITCH_HALF_WINDOW = 3
"""Half width of the Hampel filter's window, samples (7 samples: ~80 ms at 85 Hz)."""
GLITCH_SIGMAS = 3.0
"""A sample farther than this many robust standard deviations from its window's median is a
glitch (Hampel's rule: Pearson, IEEE Trans. Control Syst. Technol. 10(1), 2002)."""
GLITCH_FLOOR_M = 2e-3
"""Smallest deviation that counts as a glitch, m (far above motion-capture noise, ~0.1 mm, so
that a hand at rest is not filtered for its noise)."""


def drop_glitches(time_s: np.ndarray, position: np.ndarray) -> np.ndarray:
    """``position`` with its glitches set to NaN: samples an outlier of the Hampel filter on any
    axis (a marker mislabelled, a stale frame at a trial's edge), which are then bridged like
    lost samples. During a movement the window's spread grows with the motion, so the movement
    itself is not taken for a glitch."""
    out = position.copy()
    n = position.shape[0]
    w = GLITCH_HALF_WINDOW
    if n < 2 * w + 1:
        return out
    from numpy.lib.stride_tricks import sliding_window_view

    # a sample near an end is judged by the first (last) full window, not by copies of itself
    centres = np.clip(np.arange(n), w, n - w - 1)
    windows = sliding_window_view(position, 2 * w + 1, axis=0)[centres - w]  # n x axes x window
    with warnings.catch_warnings():  # windows of lost samples only: NaN, judged below as such
        warnings.simplefilter("ignore", RuntimeWarning)
        median = np.nanmedian(windows, axis=2)
        spread = 1.4826 * np.nanmedian(np.abs(windows - median[..., None]), axis=2)
    deviation = np.abs(position - median)
    bad = (deviation > np.maximum(GLITCH_SIGMAS * spread, GLITCH_FLOOR_M)).any(axis=1)
    out[bad] = np.nan
    return out


def usable_part(time_s: np.ndarray, values: np.ndarray, max_gap_s: float) -> tuple[int, float]:
    """How many leading samples of a log can be used: up to the first gap longer than
    ``max_gap_s`` (all, if there is none), and that gap's length, s (0 if none). A gap is a run
    of lost (NaN) rows, from the last good sample before it to the first after it, or a step
    in time between two samples (rows the logger never wrote)."""
    lost = np.isnan(values).any(axis=1)
    first_gap = (values.shape[0], 0.0)
    if lost.any():
        edges = np.flatnonzero(np.diff(np.concatenate(([0], lost.view(np.int8), [0]))))
        for first, end in zip(edges[::2], edges[1::2]):
            before = time_s[first - 1] if first > 0 else time_s[first]
            after = time_s[end] if end < time_s.size else time_s[end - 1]
            if after - before > max_gap_s:
                first_gap = (int(first), float(after - before))
                break
    steps = np.flatnonzero(np.diff(time_s) > max_gap_s)
    if steps.size and steps[0] + 1 < first_gap[0]:
        k = int(steps[0])
        first_gap = (k + 1, float(time_s[k + 1] - time_s[k]))
    return first_gap


def minimum_jerk_fraction(threshold: float) -> float:
    """The fraction of a minimum-jerk movement's duration between its onset and offset at
    ``threshold`` times its peak speed: the speed is ``30 s^2 (1 - s)^2`` of its mean, peak
    1.875, so ``s (1 - s) = sqrt(threshold) / 4`` and the fraction is
    ``sqrt(1 - sqrt(threshold))`` (0.881 at 5 %)."""
    return float(np.sqrt(1.0 - np.sqrt(threshold)))


@dataclass(frozen=True)
class CleanTrial:
    """A logged trial cleaned for differentiating, on a uniform time base.

    Attributes
    ----------
    time_s : numpy.ndarray
        Uniform times, s (the log's median period), from the log's first usable sample.
    position_m, velocity_m_s, acceleration_m_s2 : numpy.ndarray
        Samples x the log's axes.
    force_n : numpy.ndarray or None
        Samples x axes, N, filtered as the motion is; None if not logged.
    where : str
        The trial in messages, with the gap that ended the usable log if one did.
    filtered : bool
        Whether the low-pass was applied.
    """

    time_s: np.ndarray
    position_m: np.ndarray
    velocity_m_s: np.ndarray
    acceleration_m_s2: np.ndarray
    force_n: np.ndarray | None
    where: str
    filtered: bool

    @property
    def period_s(self) -> float:
        """The uniform sample period, s."""
        return float(self.time_s[1] - self.time_s[0])


def clean_trial(trial: Any, mapping: Any, where: str) -> CleanTrial:
    """A logged trial (:class:`~study.people_logs.trials.LoggedTrial`) cleaned as the module's
    docstring says: glitches dropped (CSV logs), the log cut at the first gap longer than
    ``mapping.max_gap_s``, shorter gaps bridged, a uniform time base, the low-pass
    (``mapping.filter_hz``; default 10 Hz for a CSV log, none for this platform's recordings)
    and the derivatives (the logged velocity where unfiltered, else a cubic spline's).

    Raises
    ------
    LogError
        Too few samples before a gap, or a cut-off the log's rate cannot carry.
    """
    cutoff = mapping.filter_hz if mapping.filter_hz is not None else (
        None if trial.recorded else CSV_FILTER_HZ)
    if trial.time_s.size < 4:
        raise LogError(f"{where}: {trial.time_s.size} samples are too few to replay")
    position = trial.position_m if trial.recorded else drop_glitches(trial.time_s,
                                                                     trial.position_m)
    usable, gap = usable_part(trial.time_s, position, mapping.max_gap_s)
    cut = (f" (the position is lost for {gap:.3f} s from t = {trial.time_s[usable - 1]:.3f} s, "
           f"longer than mapping.max_gap_s {mapping.max_gap_s} s can bridge)") if gap else ""
    if usable < 4:
        raise LogError(f"{where}: too few samples before a gap to replay{cut}")
    if gap:  # the log ends at the gap: what follows cannot be told
        trial = replace(trial, time_s=trial.time_s[:usable], position_m=position[:usable],
                        force_n=None if trial.force_n is None else trial.force_n[:usable],
                        velocity_m_s=None if trial.velocity_m_s is None
                        else trial.velocity_m_s[:usable])
        position = position[:usable]
        where = where + cut
    position = bridge_gaps(trial.time_s, position, mapping.max_gap_s, where)
    stacked = position if trial.force_n is None else np.hstack([position, trial.force_n])
    if trial.velocity_m_s is not None:
        stacked = np.hstack([stacked, trial.velocity_m_s])
    time, stacked = uniform_time(trial.time_s, stacked)
    d = position.shape[1]
    rate = 1.0 / float(time[1] - time[0])
    if cutoff is not None:
        stacked = low_pass(stacked, rate, cutoff, where)
    position = stacked[:, :d]
    force = None if trial.force_n is None else stacked[:, d:2 * d]
    logged_v = None if trial.velocity_m_s is None or cutoff is not None else stacked[:, -d:]
    if logged_v is not None:
        velocity, acceleration = logged_v, np.gradient(logged_v, time, axis=0)
    else:
        from scipy.interpolate import CubicSpline

        spline = CubicSpline(time, position, axis=0)
        velocity, acceleration = spline(time, 1), spline(time, 2)
    return CleanTrial(time, position, velocity, acceleration, force, where, cutoff is not None)


def bridge_gaps(time_s: np.ndarray, values: np.ndarray, max_gap_s: float,
                where: str) -> np.ndarray:
    """``values`` (samples x axes) with NaN rows filled by linear interpolation in time.

    A run of NaN rows is bridged when the time from the last good sample before it to the first
    good one after it is at most ``max_gap_s``; lost samples at the very start or end are
    filled with the nearest good one under the same bound.

    Raises
    ------
    LogError
        ``where``: the first gap longer than ``max_gap_s``, or no good sample at all.
    """
    lost = np.isnan(values).any(axis=1)
    if not lost.any():
        return values
    good = np.flatnonzero(~lost)
    if good.size < 2:
        raise LogError(f"{where}: fewer than two samples with a position")
    edges = np.flatnonzero(np.diff(np.concatenate(([0], lost.view(np.int8), [0]))))
    for first, end in zip(edges[::2], edges[1::2]):  # lost rows first .. end - 1
        before = time_s[first - 1] if first > 0 else time_s[first]
        after = time_s[end] if end < time_s.size else time_s[end - 1]
        if after - before > max_gap_s:
            raise LogError(f"{where}: the position is lost for {after - before:.3f} s from "
                           f"t = {time_s[first]:.3f} s ({end - first} samples), longer than "
                           f"the {max_gap_s} s that can be bridged (mapping.max_gap_s)")
    out = values.copy()
    for axis in range(values.shape[1]):
        out[lost, axis] = np.interp(time_s[lost], time_s[good], values[good, axis])
    return out


def uniform_time(time_s: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``values`` linearly interpolated onto a uniform time base from the first to the last
    sample at the log's median sample period (unchanged when the log is uniform already)."""
    steps = np.diff(time_s)
    period = float(np.median(steps))
    if np.allclose(steps, period, rtol=1e-6, atol=1e-12):
        return time_s, values
    n = int(np.floor((time_s[-1] - time_s[0]) / period + 1e-9)) + 1
    grid = time_s[0] + period * np.arange(n)
    out = np.column_stack([np.interp(grid, time_s, values[:, a]) for a in range(values.shape[1])])
    return grid, out


def low_pass(values: np.ndarray, rate_hz: float, cutoff_hz: float, where: str) -> np.ndarray:
    """Zero-phase second-order Butterworth low-pass of each column.

    Raises
    ------
    LogError
        If the cut-off is not below the Nyquist frequency, or the trial is too short to filter.
    """
    from scipy.signal import butter, sosfiltfilt

    if not cutoff_hz < 0.5 * rate_hz:
        raise LogError(f"{where}: mapping.filter_hz {cutoff_hz} Hz is not below half the log's "
                       f"sample rate ({0.5 * rate_hz:.4g} Hz)")
    sos = butter(2, cutoff_hz, fs=rate_hz, output="sos")
    pad = min(values.shape[0] - 1, 3 * (2 * len(sos) + 1))
    if values.shape[0] < 4:
        raise LogError(f"{where}: {values.shape[0]} samples are too few to filter")
    return sosfiltfilt(sos, values, axis=0, padlen=pad)


def movement_landmarks(time_s: np.ndarray, speed_m_s: np.ndarray, threshold: float,
                       where: str) -> tuple[float, float]:
    """Onset and offset of the (first) movement, s.

    The movement is the first stretch of samples at or above ``threshold`` times the trial's
    peak speed that reaches half that peak (a twitch before it does not count; a return
    movement after it is not the reach); onset and offset are its first and last samples.

    Raises
    ------
    LogError
        If the hand does not move, or the log ends before the movement comes to rest.
    """
    top = float(np.max(speed_m_s, initial=0.0))
    if not top > 0.0:
        raise LogError(f"{where}: the hand does not move")
    fast = speed_m_s >= threshold * top
    edges = np.flatnonzero(np.diff(np.concatenate(([0], fast.view(np.int8), [0]))))
    for first, end in zip(edges[::2], edges[1::2]):  # samples first .. end - 1
        if speed_m_s[first:end].max() >= 0.5 * top:
            if end == speed_m_s.size:
                raise LogError(f"{where}: the log ends before the movement comes to rest (its "
                               f"speed stays above {threshold:g} of its peak): it is shorter "
                               "than a trial")
            return float(time_s[first]), float(time_s[end - 1])
    raise AssertionError("the peak belongs to a stretch")  # pragma: no cover
