"""001's offline bandwidth over the choices 001 does not publish: a map, never one number.

001's 35 Hz (Fig. 7, dotted line) is "software simulation using data from passive user
interactions": its estimate applied to recorded signals. How it comes out depends on choices 001
does not print, and this module computes the bandwidth over them, from a transparency run's
recordings of one condition (by default the reference condition, ``none``):

- **Eq. 12-13 as printed** (:func:`~study.control.offline_cancellation.printed_cancellation`):
  the per-sample right pseudo-inverse returns each sample's torque exactly, so the result is set
  by Eq. 13's gain ``K_C``, the samples ``n`` between an estimate and its use, and the low-pass
  on the signals (``K_C = 1, n = 0`` gives back the desired force up to the filter);
- **the batch least squares** the platform's report uses
  (:func:`~study.control.offline_cancellation.batch_cancellation`): one parameter vector for the
  whole run, whose bandwidth follows the filter's cut-off.

Each cell is the mean over the condition's trials of 001's +-3 dB bandwidth
(:func:`~study.stability.transparency.estimate_transparency`) of ``(F_M + f) / F_D``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from study.control.offline_cancellation import (batch_cancellation, filter_chirp,
                                                printed_cancellation)
from study.errors import StudyError
from study.run.folder import PROTOCOL_FILE, load_trials
from study.run.recorded import recorded_transparency
from study.stability.transparency import estimate_transparency
from study.studies.transparency.recordings import chirp_samples, reference_condition

__all__ = ["OfflineMap", "offline_map", "GAINS", "LAGS", "PRINTED_FILTERS_HZ",
           "BATCH_FILTERS_HZ"]

GAINS: tuple[float, ...] = (0.5, 0.6, 0.7, 0.72, 0.735, 0.75, 0.8, 0.9, 1.0)
"""Eq. 13's gain ``K_C`` (001: "diagonal, positive definite"; no value)."""
LAGS: tuple[int, ...] = (0, 1, 2, 5, 10)
"""Samples between an estimate and its use (001 does not say; one sample is the least a
real-time loop takes)."""
PRINTED_FILTERS_HZ: tuple[float, ...] = (30.0, 50.0, 100.0)
"""Cut-offs of the zero-phase low-pass for Eq. 12-13 as printed, Hz (001 names no filter)."""
BATCH_FILTERS_HZ: tuple[float, ...] = (20.0, 30.0, 50.0, 70.0, 100.0)
"""Cut-offs for the batch least squares, Hz."""


@dataclass(frozen=True)
class OfflineMap:
    """001's offline bandwidth over gain, lag and filter (module docstring), Hz.

    Attributes
    ----------
    condition : str
        The condition whose recordings were evaluated.
    trials : int
        How many (each cell is their mean).
    gains, lags, printed_filters_hz, batch_filters_hz : tuple
        The grid.
    printed : numpy.ndarray
        Mean bandwidth of Eq. 12-13 as printed, ``[filter, lag, gain]``, Hz (NaN where no trial
        gave one).
    batch : numpy.ndarray
        Mean bandwidth of the batch least squares per filter, Hz.
    closed_loop_hz : float
        The condition's mean bandwidth as the trials ran (``G_T = F_M / F_D``), Hz.
    """

    condition: str
    trials: int
    gains: tuple[float, ...]
    lags: tuple[int, ...]
    printed_filters_hz: tuple[float, ...]
    batch_filters_hz: tuple[float, ...]
    printed: np.ndarray
    batch: np.ndarray
    closed_loop_hz: float

    def span(self, evaluation: str) -> tuple[float, float]:
        """The lowest and highest mean bandwidth of ``printed`` or ``batch`` over its grid, Hz."""
        values = self.printed if evaluation == "printed" else self.batch
        finite = values[np.isfinite(values)]
        return ((math.nan, math.nan) if finite.size == 0
                else (float(finite.min()), float(finite.max())))

    def to_dict(self) -> dict[str, Any]:
        """The grid and the bandwidths (NaN as None)."""
        return _plain({"condition": self.condition, "trials": self.trials,
                       "gains": self.gains, "lags": self.lags,
                       "printed_filters_hz": self.printed_filters_hz,
                       "batch_filters_hz": self.batch_filters_hz,
                       "printed_hz": self.printed.tolist(), "batch_hz": self.batch.tolist(),
                       "closed_loop_hz": self.closed_loop_hz,
                       "printed_span_hz": self.span("printed"),
                       "batch_span_hz": self.span("batch")})


def _plain(value: Any) -> Any:
    """``value`` with tuples as lists and NaN as None (for JSON)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return None if isinstance(value, float) and math.isnan(value) else value


def _check_grid(gains: Sequence[float], lags: Sequence[int],
                *filters: Sequence[float]) -> None:
    if not gains or any(not (isinstance(g, (int, float)) and 0.0 < g <= 2.0) for g in gains):
        raise StudyError(f"gains {list(gains)}: each K_C must lie in (0, 2]")
    if not lags or any(isinstance(n, bool) or not isinstance(n, int) or not 0 <= n <= 1000
                       for n in lags):
        raise StudyError(f"lags {list(lags)}: each must be a whole number of samples, 0 to 1000")
    for cutoffs in filters:
        if not cutoffs or any(not (isinstance(f, (int, float)) and f > 0.0) for f in cutoffs):
            raise StudyError(f"filters {list(cutoffs)}: each cut-off must be positive, Hz")


def offline_map(folder: Path, condition: str | None = None, *,
                gains: Sequence[float] = GAINS, lags: Sequence[int] = LAGS,
                printed_filters_hz: Sequence[float] = PRINTED_FILTERS_HZ,
                batch_filters_hz: Sequence[float] = BATCH_FILTERS_HZ) -> OfflineMap:
    """001's offline bandwidth of a transparency run's recordings over the grid (module
    docstring).

    Parameters
    ----------
    folder : Path
        A finished run of task ``transparency_chirp``.
    condition : str, optional
        The condition to evaluate; by default the report's reference condition (the first level
        of the first factor).
    gains, lags, printed_filters_hz, batch_filters_hz : sequence
        The grid (defaults: :data:`GAINS`, :data:`LAGS`, :data:`PRINTED_FILTERS_HZ`,
        :data:`BATCH_FILTERS_HZ`); a cut-off must lie below the Nyquist frequency.

    Raises
    ------
    study.errors.StudyError
        On a grid value out of range, an unknown condition, or a run without finished chirps.
    """
    from study.protocol.load import load_spec

    gains, lags = tuple(float(g) for g in gains), tuple(lags)
    printed_f, batch_f = tuple(printed_filters_hz), tuple(batch_filters_hz)
    _check_grid(gains, lags, printed_f, batch_f)
    folder = Path(folder)
    spec, _ = load_spec(folder / PROTOCOL_FILE)
    table = load_trials(folder)
    conditions = list(dict.fromkeys(table["condition"]))
    condition = reference_condition(spec, table) if condition is None else condition
    if condition not in conditions:
        raise StudyError(f"{folder}: no condition {condition!r}; the run has "
                         f"{', '.join(conditions)}")
    trials = [t for t in recorded_transparency(folder) if t.condition == condition]
    if not trials:
        raise StudyError(f"{folder}: no finished chirp of condition {condition!r}")
    printed = np.full((len(trials), len(printed_f), len(lags), len(gains)), math.nan)
    batch = np.full((len(trials), len(batch_f)), math.nan)
    for i, (t, samples, params, device) in enumerate(chirp_samples(folder, trials)):
        def bandwidth(force: np.ndarray) -> float:
            return estimate_transparency(samples["desired_force_n"], force, round(t.rate_hz, 6),
                                         band_hz=t.estimate.band_hz,
                                         resolution_hz=params.task.resolution_hz).bandwidth_hz

        direction = params.task.unit_direction
        for cutoff in sorted(set(printed_f) | set(batch_f)):
            chirp = filter_chirp(samples, t.rate_hz, device, cutoff)
            if cutoff in batch_f:
                result = batch_cancellation(chirp, device, direction)
                batch[i, batch_f.index(cutoff)] = bandwidth(result.compensated_force)
            if cutoff in printed_f:
                forces = printed_cancellation(chirp, direction, lags)
                for j, lag in enumerate(lags):
                    for k, gain in enumerate(gains):
                        printed[i, printed_f.index(cutoff), j, k] = bandwidth(
                            chirp.measured + gain * forces[lag])
    closed = float(np.mean([t.estimate.bandwidth_hz for t in trials]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a cell no trial gave stays NaN
        return OfflineMap(condition, len(trials), gains, lags, printed_f, batch_f,
                          np.nanmean(printed, axis=0), np.nanmean(batch, axis=0), closed)
