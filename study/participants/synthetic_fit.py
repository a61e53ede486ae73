"""Fitting the wall-reach synthetic participant (:mod:`study.participants.synthetic`) to a
logged person.

Motor side, from the logged motion and force of each trial. The model's hand pushes the handle
with ``F = K (x_eq - x) + B (v_eq - v) - m a`` about a minimum-jerk equilibrium point
``x_eq = x0 + A p(t / D)`` from the start ``x0`` (Flash and Hogan 1985), held over each controller
period as the task's loop holds it. Averaged over a period (the recorded force is the period's
mean) this is linear in ``(K, B, m, K A, B A)`` once ``D`` is given:

    F_k = K (x0 - xbar_k) - B vbar_k - m abar_k + (K A) p(t_k / D) + (B A) p'(t_k / D) / D,

with ``xbar``, ``vbar``, ``abar`` the period's mean position, velocity and acceleration. Each
trial's ``D`` minimises the least-squares residual (a grid, then a bounded search: variable
projection, Golub and Pereyra 1973); then ``K``, ``B`` and ``m`` are one least-squares fit over
all the person's trials, each with its own ``K A`` and ``B A``, their standard errors from the
residual variance. The movement time is the geometric mean of the trials' ``D``; the motor
noise the pooled SD of ``log D`` and of the amplitude ``A`` relative to the task's
(start -> target, or the mean ``A``), the model's ``A (1 + s N)`` and ``D exp(s N)``. A log
without force gives the movement time (between the 5 % speed landmarks) only.

Answering side, from each trial's measures and answers (:mod:`study.stats.ordinal_fit`, the
model's own cut-points). ``felt_stiffness`` items: ``y* = g (log k_felt - log k_ref) + bias + s e``
with ``s^2 = 1 + (g w)^2`` (the Weber noise), so the fit's slope is the rating gain ``g``, its
noise gives the Weber fraction ``w``, and its offset ``bias - g log k_ref``; ``k_ref`` and the
bias are not told apart by the answers, so ``k_ref`` is held at the population's mean and the
bias carries the rest. ``smoothness`` items: ``y* = g (0.5 - log(1 + vib / v_0)) + bias + e``,
fitted with the gain (from a stiffness item when there is one) and ``s = 1`` held, ``v_0`` at
the population's mean.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from study.participants.fitting import Estimate, FitContext, PersonFit
from study.participants.minimum_jerk import minimum_jerk_profile

__all__ = ["fit_person", "fit_reach", "ReachFit"]

_DURATIONS_S = (0.1, 4.0)
_STIFFNESS_FLOOR_N_PER_M = 1.0  # as the model's judgement floors the felt stiffness


class ReachFit:
    """One trial's motor fit: ``D`` and the least-squares pieces for the pooled fit."""

    def __init__(self, duration_s: float, design: np.ndarray, force: np.ndarray,
                 residual: float) -> None:
        self.duration_s = duration_s
        self.design = design
        self.force = force
        self.residual = residual


def _period_means(t: np.ndarray, x: np.ndarray, v: np.ndarray, f: np.ndarray):
    T = float(t[1] - t[0])
    xbar = 0.5 * (x[:-1] + x[1:])
    vbar = np.diff(x) / T
    abar = np.diff(v) / T
    return t[:-1], xbar, vbar, abar, f[:-1]


def _design(tk: np.ndarray, x0: float, xbar: np.ndarray, vbar: np.ndarray, abar: np.ndarray,
            duration: float) -> np.ndarray:
    p, dp, _ = minimum_jerk_profile(tk / duration)
    return np.column_stack([x0 - xbar, -vbar, -abar, p, dp / duration])


def fit_reach(t: np.ndarray, x: np.ndarray, v: np.ndarray, f: np.ndarray) -> ReachFit:
    """The motor fit of one trial (see the module docstring): samples at the controller
    period, from the trial's start at rest."""
    from scipy.optimize import minimize_scalar

    tk, xbar, vbar, abar, fk = _period_means(t, x, v, f)
    x0 = float(x[0])

    def residual(duration: float) -> float:
        design = _design(tk, x0, xbar, vbar, abar, duration)
        theta, *_ = np.linalg.lstsq(design, fk, rcond=None)
        r = fk - design @ theta
        return float(r @ r)

    grid = np.geomspace(*_DURATIONS_S, 60)
    values = [residual(d) for d in grid]
    i = int(np.argmin(values))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    best = minimize_scalar(residual, bounds=(lo, hi), method="bounded",
                           options={"xatol": 1e-6})
    duration = float(best.x)
    return ReachFit(duration, _design(tk, x0, xbar, vbar, abar, duration), fk, float(best.fun))


def _motor(trials: Sequence, task) -> tuple[dict[str, Estimate], list[str], int]:
    """Hand mass, damping, stiffness, movement time and motor noise from the trials that have
    force."""
    notes: list[str] = []
    usable = [t for t in trials if t.force_n is not None and t.status == "ok"
              and t.time_s.size > 20]
    if not usable:
        return {}, ["no trial with force: hand mass, damping and stiffness not fitted"], 0
    fits = []
    for trial in usable:
        v = (trial.velocity_m_s[:, 0] if trial.velocity_m_s is not None
             else np.gradient(trial.position_m[:, 0], trial.time_s))
        fits.append(fit_reach(trial.time_s, trial.position_m[:, 0], v, trial.force_n[:, 0]))
    n = len(fits)
    rows = sum(fit.force.size for fit in fits)
    design = np.zeros((rows, 3 + 2 * n))
    force = np.concatenate([fit.force for fit in fits])
    at = 0
    for j, fit in enumerate(fits):
        m = fit.force.size
        design[at:at + m, :3] = fit.design[:, :3]
        design[at:at + m, 3 + 2 * j:5 + 2 * j] = fit.design[:, 3:]
        at += m
    theta, *_ = np.linalg.lstsq(design, force, rcond=None)
    r = force - design @ theta
    dof = max(rows - design.shape[1], 1)
    cov = float(r @ r) / dof * np.linalg.pinv(design.T @ design)
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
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
        planned = (task.target - task.start) if task is not None else float(np.mean(amplitudes))
        relative = amplitudes / planned - 1.0
        noise = math.sqrt(0.5 * (np.var(log_d, ddof=1) + np.var(relative, ddof=1)))
        out["motor_noise"] = Estimate(noise, noise / math.sqrt(2 * (n - 1)))
    else:
        notes.append("one trial: no motor noise")
    return out, notes, n


def _answers(trials: Sequence, context: FitContext, gain_hint: float | None
             ) -> tuple[dict[str, Estimate], dict[str, Estimate], list[str]]:
    from study.stats.ordinal_fit import fit_cumulative_probit

    traits: dict[str, Estimate] = {}
    biases: dict[str, Estimate] = {}
    notes: list[str] = []
    population = context.population
    answered = [t for t in trials if t.ratings and t.measures and t.status == "ok"]
    by_feature = {q.feature: q for q in context.questions}
    stiffness_q = by_feature.get("felt_stiffness")
    gain = gain_hint
    if stiffness_q is not None:
        pairs = [(t.ratings.get(stiffness_q.name), t.measures.get("felt_stiffness_n_per_m"))
                 for t in answered]
        pairs = [(a, k) for a, k in pairs if a is not None and k is not None]
        if len(pairs) >= 3:
            reference = float(population["stiffness_reference"].mean)
            y = np.array([a for a, _ in pairs], dtype=float)
            # centred on the reference: the offset is the bias, its error where the data are
            x = (np.log(np.maximum([k for _, k in pairs], _STIFFNESS_FLOOR_N_PER_M))
                 - math.log(reference))
            fit = fit_cumulative_probit(y, x, stiffness_q.scale)
            gain = fit.slope
            traits["rating_gain"] = Estimate(fit.slope, fit.slope_se)
            if fit.slope > 0 and fit.noise > 1.0:
                w = math.sqrt(fit.noise ** 2 - 1.0) / fit.slope
                # d w / d s = s / (g sqrt(s^2 - 1)); the gain's error left out (correlated)
                w_se = fit.noise / (fit.slope * math.sqrt(fit.noise ** 2 - 1.0)) * fit.noise_se
                traits["stiffness_weber"] = Estimate(w, w_se)
            else:
                notes.append("the stiffness answers are no noisier than the response noise: "
                             "Weber fraction not fitted")
            biases[stiffness_q.name] = Estimate(fit.offset, fit.offset_se)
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
                gain = -fit.slope
                traits.setdefault("rating_gain", Estimate(-fit.slope, fit.slope_se))
            else:
                fit = fit_cumulative_probit(y, x, smooth_q.scale, noise=1.0, slope=-gain)
            biases[smooth_q.name] = Estimate(fit.offset - 0.5 * gain, fit.offset_se)
        else:
            notes.append(f"fewer than three answers to {smooth_q.name}: not fitted")
    return traits, biases, notes


def fit_person(person, context: FitContext) -> PersonFit:
    """The synthetic participant's traits of one logged person (see the module docstring)."""
    motor, notes, used = _motor(person.trials, context.task)
    if not motor:
        durations = []
        for trial in person.trials:
            speed = np.abs(np.gradient(trial.position_m[:, 0], trial.time_s))
            from study.logs.signal import movement_landmarks

            onset, offset = movement_landmarks(trial.time_s, speed, 0.05, trial.source)
            durations.append(offset - onset)
        if durations:
            log_d = np.log(durations)
            motor["movement_time"] = Estimate(float(np.exp(log_d.mean())), math.nan)
    traits, biases, more = _answers(person.trials, context, None)
    return PersonFit(person.name, {**motor, **traits}, biases, used or len(person.trials),
                     tuple(notes + more))
