"""Fitting the wall-reach synthetic participant (:mod:`study.participants.synthetic`) to a
logged person.

Motor side, from the logged motion and force of each trial. The model's hand pushes the handle
with ``F = K (x_eq - x) + B (v_eq - v) - m a`` about a minimum-jerk equilibrium point
``x_eq = x0 + A p((t - t0) / D)`` from the start ``x0`` (Flash and Hogan 1985). Given the
movement's onset ``t0`` and duration ``D`` this is linear in ``(K, B, m, K A, B A)``:
    F = K (x0 - x) - B v - m a + (K A) p((t - t0) / D) + (B A) p'((t - t0) / D) / D.

* A recording of this platform is fitted as its loop ran: the equilibrium point held over each
  controller period from the trial's start (``t0 = 0``), and each term the period's mean (the
  recorded force is the period's mean force).
* A CSV log is cleaned first (:func:`~study.people_logs.signal.clean_trial`: glitches, gaps, a uniform
  base, the 10 Hz low-pass) and fitted sample by sample; the regressors pass through the same
  zero-phase filter as the force and motion (the equation is linear, so it holds between the
  filtered signals), and the onset ``t0`` is searched too.

A recording states each trial's ``D`` (its measure ``movement_time_s``), taken as it is;
otherwise each trial's ``D`` (and ``t0``) minimises the least-squares residual (a grid, then a
bounded search: variable projection, Golub and Pereyra 1973); then ``K``, ``B`` and ``m`` are one
least-squares fit over all the person's trials, each with its own ``K A`` and ``B A``, with
standard errors robust to residuals correlated within a trial (clustered by trial: Liang and
Zeger 1986). The movement time is the geometric mean of the ``D``; the motor noise the pooled SD
of ``log D`` and of the amplitude ``A`` relative to the task's (start -> target, or the mean
``A``), the model's ``A (1 + s N)`` and ``D exp(s N)``. A log without force gives the movement
time only: the time between the speed landmarks over the fraction of a minimum-jerk movement
they span (:func:`~study.people_logs.signal.minimum_jerk_fraction`).

Answering side, from each trial's measures and answers (:mod:`study.stats.ordinal_fit`, the
model's own cut-points); a log without measures (a CSV log) has none fitted.

* ``felt_stiffness`` items: ``y* = g (log k_felt - log k_ref) + bias + s e``, with
  ``s^2 = 1 + (g w)^2`` (the Weber noise), fitted as ``s = sqrt(1 + l^2)``: the slope is the
  rating gain ``g`` and ``w = |l| / g`` the Weber fraction (``w = 0`` is an ordinary value of
  the fit, not a failure). ``k_ref`` and the bias are not told apart by the answers: ``k_ref``
  is held at the population's mean, and the bias carries the rest.
* ``smoothness`` items: ``y* = g (0.5 - log(1 + vib / v_0)) + bias + e``, fitted with the gain
  (from a stiffness item when there is one) and ``s = 1`` held, ``v_0`` at the population's
  mean.

Held traits are reported in :attr:`~study.participants.fitting.PersonFit.held`, so that the
fitted population holds them still too (their spread is in the biases already).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from study.errors import LogError
from study.participants.fitting import Estimate, FitContext, PersonFit, geometric_mean
from study.participants.minimum_jerk import minimum_jerk_profile
from study.participants.synthetic import STIFFNESS_FLOOR_N_PER_M
from study.people_logs.config import LogMapping
from study.people_logs.signal import (clean_trial, low_pass, minimum_jerk_fraction,
                                      movement_landmarks)
from study.stats.ordinal_fit import fit_cumulative_probit
from study.stats.regression import clustered_se

__all__ = ["fit_person", "fit_reach", "ReachFit"]

_DURATIONS_S = (0.1, 4.0)
_ONSET_SPAN_S = 0.5  # how far before the first landmark a CSV log's equilibrium may start
_ONSET_STEP_S = 0.01


class ReachFit:
    """One trial's motor fit: its duration, onset and design for the pooled fit."""

    def __init__(self, duration_s: float, onset_s: float, design: np.ndarray,
                 force: np.ndarray, residual: float) -> None:
        self.duration_s = duration_s
        self.onset_s = onset_s
        self.design = design
        self.force = force
        self.residual = residual


def _profile_columns(t: np.ndarray, onset: float, duration: float,
                     smooth: Any) -> np.ndarray:
    p, dp, _ = minimum_jerk_profile((t - onset) / duration)
    return smooth(np.column_stack([p, dp / duration]))


def fit_reach(t: np.ndarray, x: np.ndarray, v: np.ndarray, a: np.ndarray, f: np.ndarray, *,
              x0: float | None = None, onsets: Sequence[float] = (0.0,),
              smooth: Any = None, duration: float | None = None) -> ReachFit:
    """The motor fit of one trial (see the module docstring).

    Parameters
    ----------
    t, x, v, a, f : numpy.ndarray
        Time (s), position (m), velocity, acceleration and the hand's force (N), per sample:
        already the regressors (period means for a recording, filtered samples for a CSV log).
    x0 : float, optional
        The start, m (default ``x[0]``).
    onsets : sequence of float
        Candidate onsets of the equilibrium point's movement, s (the best is kept).
    smooth : callable, optional
        The filter the signals went through, applied to the profile columns (default none).
    duration : float, optional
        The movement time when the log states it (a recording's ``movement_time_s``): taken as
        it is, with the first onset, instead of searched.
    """
    from scipy.optimize import minimize_scalar

    smooth = smooth or (lambda columns: columns)
    x0 = float(x[0]) if x0 is None else float(x0)
    fixed = np.column_stack([x0 - x, -v, -a])

    def residual(duration: float, onset: float) -> float:
        design = np.hstack([fixed, _profile_columns(t, onset, duration, smooth)])
        theta, *_ = np.linalg.lstsq(design, f, rcond=None)
        r = f - design @ theta
        return float(r @ r)

    if duration is not None:
        onset = float(onsets[0])
        design = np.hstack([fixed, _profile_columns(t, onset, duration, smooth)])
        return ReachFit(float(duration), onset, design, f, residual(duration, onset))
    grid = np.geomspace(*_DURATIONS_S, 120)
    best = (math.inf, 0.0, 0.0)
    for onset in onsets:
        values = [residual(d, onset) for d in grid]
        i = int(np.argmin(values))
        if values[i] < best[0]:
            best = (values[i], float(grid[i]), float(onset))
    _, d0, onset = best
    i = int(np.argmin(np.abs(grid - d0)))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    found = minimize_scalar(lambda d: residual(d, onset), bounds=(lo, hi), method="bounded",
                            options={"xatol": 1e-6})
    duration = float(found.x)
    design = np.hstack([fixed, _profile_columns(t, onset, duration, smooth)])
    return ReachFit(duration, onset, design, f, float(found.fun))


def _recorded_regressors(trial: Any) -> tuple[np.ndarray, ...]:
    """A recording's samples as the loop's period means: ``t_k, xbar, vbar, abar, F_k``."""
    t, x = trial.time_s, trial.position_m[:, 0]
    v = trial.velocity_m_s[:, 0]
    T = float(t[1] - t[0])
    return (t[:-1], 0.5 * (x[:-1] + x[1:]), np.diff(x) / T, np.diff(v) / T,
            trial.force_n[:-1, 0])


def _fit_trial(trial: Any, mapping: Any) -> ReachFit:
    """One trial's :class:`ReachFit`, as recorded or from a cleaned CSV log."""
    if trial.recorded and trial.velocity_m_s is not None:
        t, xbar, vbar, abar, f = _recorded_regressors(trial)
        return fit_reach(t, xbar, vbar, abar, f, x0=float(trial.position_m[0, 0]),
                         duration=trial.movement_time_s)

    where = f"{trial.source}: trial {trial.trial}"
    clean = clean_trial(trial, mapping, where)
    speed = np.sqrt(np.einsum("ij,ij->i", clean.velocity_m_s, clean.velocity_m_s))
    first, _ = movement_landmarks(clean.time_s, speed, mapping.onset_threshold, clean.where)
    onsets = np.arange(max(first - _ONSET_SPAN_S, float(clean.time_s[0])), first + 1e-9,
                       _ONSET_STEP_S)
    cutoff = mapping.filter_hz or 10.0
    rate = 1.0 / clean.period_s
    smooth = ((lambda columns: low_pass(columns, rate, cutoff, clean.where)) if clean.filtered
              else None)
    return fit_reach(clean.time_s, clean.position_m[:, 0], clean.velocity_m_s[:, 0],
                     clean.acceleration_m_s2[:, 0], clean.force_n[:, 0], onsets=onsets,
                     smooth=smooth)


def _motor(trials: Sequence, context: FitContext
           ) -> tuple[dict[str, Estimate], list[str], int]:
    """Hand mass, damping, stiffness, movement time and motor noise from the trials that have
    force."""

    mapping = context.mapping or LogMapping()
    notes: list[str] = []
    usable = [t for t in trials if t.force_n is not None and t.status == "ok"
              and t.time_s.size > 20]
    if not usable:
        return {}, ["no trial with force: hand mass, damping and stiffness not fitted"], 0
    fits = []
    for trial in usable:
        try:
            fits.append(_fit_trial(trial, mapping))
        except (LogError, np.linalg.LinAlgError, ValueError) as exc:
            notes.append(f"trial {trial.trial} left out of the motor fit: {exc}")
    if not fits:
        return {}, notes, 0
    n = len(fits)
    rows = sum(fit.force.size for fit in fits)
    design = np.zeros((rows, 3 + 2 * n))
    force = np.concatenate([fit.force for fit in fits])
    clusters, at = [], 0
    for j, fit in enumerate(fits):
        m = fit.force.size
        design[at:at + m, :3] = fit.design[:, :3]
        design[at:at + m, 3 + 2 * j:5 + 2 * j] = fit.design[:, 3:]
        clusters.append(slice(at, at + m))
        at += m
    theta, *_ = np.linalg.lstsq(design, force, rcond=None)
    se = clustered_se(design, force - design @ theta, clusters)
    k, b, m_h = theta[:3]
    out = {"hand_stiffness": Estimate(float(k), float(se[0])),
           "hand_damping": Estimate(float(b), float(se[1])),
           "hand_mass": Estimate(float(m_h), float(se[2]))}
    durations = np.array([fit.duration_s for fit in fits])
    amplitudes = theta[3::2] / k if k > 0 else np.full(n, np.nan)
    log_d = np.log(durations)
    out["movement_time"] = Estimate(float(np.exp(log_d.mean())),
                                    float(np.exp(log_d.mean()) * log_d.std(ddof=1) / math.sqrt(n))
                                    if n > 1 else math.nan)
    if n > 1:
        task = context.params.task if context.params is not None else None
        planned = (task.target - task.start) if task is not None else float(np.mean(amplitudes))
        relative = amplitudes / planned - 1.0
        noise = math.sqrt(0.5 * (np.var(log_d, ddof=1) + np.var(relative, ddof=1)))
        # a variance pooled over 2 (n - 1) degrees of freedom: SE(s) = s / sqrt(2 dof)
        out["motor_noise"] = Estimate(noise, noise / math.sqrt(4 * (n - 1)))
    else:
        notes.append("one trial: no motor noise")
    return out, notes, n


def _movement_time_from_motion(trials: Sequence, context: FitContext
                               ) -> tuple[dict[str, Estimate], list[str]]:
    """The movement time of a log without force, from its speed landmarks."""

    mapping = context.mapping or LogMapping()
    durations, notes = [], []
    for trial in trials:
        where = f"{trial.source}: trial {trial.trial}"
        try:
            clean = clean_trial(trial, mapping, where)
            speed = np.sqrt(np.einsum("ij,ij->i", clean.velocity_m_s, clean.velocity_m_s))
            onset, offset = movement_landmarks(clean.time_s, speed, mapping.onset_threshold,
                                               clean.where)
        except LogError as exc:
            notes.append(f"trial {trial.trial} left out: {exc}")
            continue
        durations.append((offset - onset) / minimum_jerk_fraction(mapping.onset_threshold))
    if not durations:
        return {}, notes
    return {"movement_time": geometric_mean(durations)}, notes


def _answers(trials: Sequence, context: FitContext
             ) -> tuple[dict[str, Estimate], dict[str, Estimate], dict[str, float], list[str]]:
    traits: dict[str, Estimate] = {}
    biases: dict[str, Estimate] = {}
    held: dict[str, float] = {}
    notes: list[str] = []
    population = context.population
    answered = [t for t in trials if t.ratings and t.measures and t.status == "ok"]
    if context.questions and not answered:
        return traits, biases, held, ["no trial with both measures and answers (a CSV log "
                                      "has no measures): the answers are not fitted"]
    by_feature = {q.feature: q for q in context.questions}
    gain = None

    def usable(fit: Any, answers: np.ndarray, item: str) -> bool:
        if np.unique(answers).size < 2:
            notes.append(f"every answer to {item} is {int(answers[0])}: not fitted")
            return False
        if not fit.converged:
            notes.append(f"the fit of {item} did not converge: not fitted")
            return False
        return True

    stiffness_q = by_feature.get("felt_stiffness")
    if stiffness_q is not None:
        pairs = [(t.ratings.get(stiffness_q.name), t.measures.get("felt_stiffness_n_per_m"))
                 for t in answered]
        pairs = [(a, k) for a, k in pairs if a is not None and k is not None]
        if len(pairs) >= 3:
            reference = float(population["stiffness_reference"].mean)
            y = np.array([a for a, _ in pairs], dtype=float)
            # centred on the reference: the offset is the bias, its error where the data are
            x = (np.log(np.maximum([k for _, k in pairs], STIFFNESS_FLOOR_N_PER_M))
                 - math.log(reference))
            fit = fit_cumulative_probit(y, x, stiffness_q.scale, noise_floor=1.0)
            if usable(fit, y, stiffness_q.name):
                gain = fit.slope
                traits["rating_gain"] = Estimate(fit.slope, fit.slope_se)
                if fit.slope > 0:
                    traits["stiffness_weber"] = Estimate(fit.excess_noise / fit.slope,
                                                         fit.excess_noise_se / fit.slope)
                biases[stiffness_q.name] = Estimate(fit.offset, fit.offset_se)
                held["stiffness_reference"] = reference
        else:
            notes.append(f"fewer than three answers to {stiffness_q.name}: not fitted")
    smooth_q = by_feature.get("smoothness")
    if smooth_q is not None:
        threshold = float(population["vibration_threshold"].mean)
        pairs = [(t.ratings.get(smooth_q.name), t.measures.get("vibration_rms_n"))
                 for t in answered]
        pairs = [(a, v) for a, v in pairs if a is not None and v is not None]
        if len(pairs) >= 3:
            y = np.array([a for a, _ in pairs], dtype=float)
            x = np.log1p(np.array([v for _, v in pairs]) / threshold)
            if gain is None:
                fit = fit_cumulative_probit(y, x, smooth_q.scale, noise=1.0)
                if usable(fit, y, smooth_q.name):
                    gain = -fit.slope
                    traits["rating_gain"] = Estimate(-fit.slope, fit.slope_se)
            else:
                fit = fit_cumulative_probit(y, x, smooth_q.scale, noise=1.0, slope=-gain)
            if gain is not None and usable(fit, y, smooth_q.name):
                biases[smooth_q.name] = Estimate(fit.offset - 0.5 * gain, fit.offset_se)
                held["vibration_threshold"] = threshold
        else:
            notes.append(f"fewer than three answers to {smooth_q.name}: not fitted")
    return traits, biases, held, notes


def fit_person(person: Any, context: FitContext) -> PersonFit:
    """The synthetic participant's traits of one logged person (see the module docstring)."""
    motor, notes, used = _motor(person.trials, context)
    if not motor:
        motor, more = _movement_time_from_motion(person.trials, context)
        notes += more
    try:
        traits, biases, held, more = _answers(person.trials, context)
    except ValueError as exc:  # answers off the questionnaire's scale, say
        raise LogError(f"{person.name}: the answers cannot be fitted: {exc}") from None
    return PersonFit(person.name, {**motor, **traits}, biases, used or len(person.trials),
                     tuple(notes + more), held)
