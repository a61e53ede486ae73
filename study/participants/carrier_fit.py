"""Fitting the pick-and-place carrier (:mod:`study.participants.carrier`) to a logged person.

Motor side. The model's hand pushes the handle with
``F = K (x_eq - x) + B (v_eq - v) + (m_h + m) a_eq + h(t) m g up - m_h a`` about its planned
path, ``h(t)`` the fraction of the weight still held as the object is set down
(:func:`~study.participants.carrier.held_fraction`, the task's ``release_s``; the path itself
lowered by the coupling's stretch times ``1 - h(t)``, a coefficient of each trial)
(the carrier's minimum-jerk transfer over the via point, :class:`~study.participants.carrier.
ViaPointReach`): along the transfer ``A p(t / D)`` with the task's amplitude ``A``, up
``rise q(t)``, rising to the apex at the time the horizontal movement passes the cylinder and
descending to the end target. Given the movement time ``D`` the force is linear in
``(K, B, m_h)`` along the transfer and in ``(K, B, m_h, K rise, B rise, (m_h + m) rise)`` up,
so each virtual trial's ``D`` is found by variable projection, and ``K``, ``B`` and ``m_h`` by
one least-squares fit over the person's virtual trials (clustered standard errors), as in
:mod:`study.participants.synthetic_fit`. The loop averages the hand's force over each
controller period and its sub-steps: the plan is averaged over the sub-step times, the state
interpolated to them. A recording states each trial's ``D`` (its measure
``movement_time_s``), which is then taken as it is; otherwise it is searched near the duration
the motion shows. A real trial's hand follows its plan exactly (its feedforward carries the
real object), so its motion gives ``D`` and ``rise`` directly. The movement time is the
geometric mean of the trials' ``D``; the motor noise the pooled SD of ``log D`` and of the rise
relative to the planned one (the model's ``rise (1 + s N)`` and ``D exp(s N)``; a ``D`` clipped
to the task's ``movement_time_range_s`` narrows the spread of ``log D``). The via point's
timing is the geometry's in this model, not a trait.

Answering side (:mod:`study.stats.ordinal_fit`, the model's cut-points), from the virtual
trials' comparison features:
* ``perceived_load``: ``y* = g (log r / w + e1) + bias + e2`` is a probit on ``log r`` with
  slope ``g / w`` and noise ``sqrt(1 + g^2)``: the fit gives the load gain ``g``, the Weber
  fraction ``w`` and the bias.
* ``realism`` is not fitted: ``y* = g_r (log(1 + d_0) - log(1 + d)) + bias + e`` with ``d``
  the perceived distance from the real trial in JNDs, whose perceptual noise sits inside the
  distance's nonlinearity; no closed-form likelihood integrates it out, and taking ``d`` at its
  noise-free value biased the recovered bias by 2 latent units (``study logs recover``). A
  simulation-based likelihood would be needed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from study.environments.pick_place_config import SCENE_X_AXIS, SCENE_Y_AXIS, scene_path
from study.errors import LogError
from study.participants.carrier import SET_DOWN_WARP, crossing_time, held_fraction
from study.participants.fitting import Estimate, FitContext, PersonFit, geometric_mean
from study.participants.minimum_jerk import minimum_jerk_profile
from study.stats.ordinal_fit import fit_cumulative_probit
from study.stats.regression import clustered_se

__all__ = ["fit_person"]

_DURATIONS_S = (0.3, 4.0)


def _geometry(params: Any) -> dict[str, float]:
    (x0, y0), (xv, yv), (x1, _) = scene_path(params.environment, params.task)
    return {"amplitude": x1 - x0, "via_fraction": crossing_time(x0, x1, xv, 1.0),
            "rise": yv - y0, "mass": params.environment.object_mass,
            "gravity": params.environment.gravity, "substeps": params.device.substeps,
            "release_s": params.task.release_s}


def _plan(t: np.ndarray, duration: float, fraction: float) -> tuple[np.ndarray, ...]:
    """The normalised plan at times ``t``: along ``p, p', p''`` and up ``q, q', q''`` (the
    descent in the carrier's warped time, :data:`~study.participants.carrier.SET_DOWN_WARP`:
    the model fitted is the carrier, whose plans all use it)."""
    p, dp, ddp = minimum_jerk_profile(t / duration)
    tv = fraction * duration
    rising = t < tv
    seg = np.where(rising, tv, duration - tv)
    k = np.where(rising, 0.0, SET_DOWN_WARP)
    u = np.clip(np.where(rising, t, t - tv) / seg, 0.0, 1.0)
    w, dw, ddw = u + k * u * (1.0 - u), 1.0 + k * (1.0 - 2.0 * u), -2.0 * k
    r, dr, ddr = minimum_jerk_profile(w)
    dr, ddr = dr * dw, ddr * dw * dw + dr * ddw
    q = np.where(rising, r, 1.0 - r)
    dq = np.where(rising, dr, -dr) / seg
    ddq = np.where(rising, ddr, -ddr) / (seg * seg)
    return p, dp / duration, ddp / duration ** 2, q, dq, ddq


def _scene(trial: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Displacement, velocity (scene along, up) and force (scene) of a recorded trial."""

    axes = np.array([SCENE_X_AXIS, SCENE_Y_AXIS], dtype=float).T  # world -> scene columns
    x = (trial.position_m - trial.position_m[0]) @ axes
    return x, trial.velocity_m_s @ axes, trial.force_n @ axes


def _virtual_rows(trial: Any, geometry: dict, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Design (rows: along then up; columns K, B, m_h, K rise, B rise, (m_h + m) rise, and with
    a set-down release ``K sag``, the lowering of the equilibrium point by the coupling's
    stretch as the weight is let go) and target of one virtual trial for a movement time
    ``duration``."""
    x, v, f = _scene(trial)
    t = trial.time_s
    T = float(t[1] - t[0])
    S = int(geometry["substeps"])
    sub = (np.arange(S) * T / S)
    times = (t[:-1, None] + sub[None, :]).ravel()
    plan = [c.reshape(-1, S).mean(axis=1) for c in _plan(times, duration,
                                                         geometry["via_fraction"])]
    p, dp, ddp, q, dq, ddq = plan
    held = held_fraction(times, duration, geometry["release_s"]).reshape(-1, S).mean(axis=1)
    w = (S - 1) / (2.0 * S)  # the sub-steps' mean state between the period's ends
    xbar = x[:-1] + w * (x[1:] - x[:-1])
    vbar = v[:-1] + w * (v[1:] - v[:-1])
    dv = (v[1:] - v[:-1]) / T
    A, m, g = geometry["amplitude"], geometry["mass"], geometry["gravity"]
    n = t.size - 1
    lowers = geometry["release_s"] > 0.0  # the hand lowers its equilibrium as it lets go
    design = np.zeros((2 * n, 7 if lowers else 6))
    target = np.zeros(2 * n)
    design[:n, 0] = A * p - xbar[:, 0]
    design[:n, 1] = A * dp - vbar[:, 0]
    design[:n, 2] = A * ddp - dv[:, 0]
    target[:n] = f[:-1, 0] - m * A * ddp
    design[n:, 0] = -xbar[:, 1]
    design[n:, 1] = -vbar[:, 1]
    design[n:, 2] = -dv[:, 1]
    design[n:, 3], design[n:, 4], design[n:, 5] = q, dq, ddq
    if lowers:  # by the coupling's stretch, unknown here: K sag is the trial's own coefficient
        design[n:, 6] = -(1.0 - held)
    target[n:] = f[:-1, 1] - m * g * held
    return design, target


def _fit_virtual(trial: Any, geometry: dict) -> tuple[float, np.ndarray, np.ndarray]:
    from scipy.optimize import minimize_scalar

    def residual(duration: float) -> float:
        design, target = _virtual_rows(trial, geometry, duration)
        theta, *_ = np.linalg.lstsq(design, target, rcond=None)
        r = target - design @ theta
        return float(r @ r)

    if trial.movement_time_s is not None:  # the recording states it (the loop's D)
        duration = float(trial.movement_time_s)
        design, target = _virtual_rows(trial, geometry, duration)
        return duration, design, target
    # The residual's valley in D is narrow (a millisecond on exact data): search near the
    # duration the motion itself shows (the handle follows its plan closely), finely.
    guess, _ = _fit_real(trial, geometry)
    grid = guess * np.linspace(0.97, 1.03, 121)
    i = int(np.argmin([residual(d) for d in grid]))
    found = minimize_scalar(residual, bounds=(grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]),
                            method="bounded", options={"xatol": 1e-6})
    design, target = _virtual_rows(trial, geometry, float(found.x))
    return float(found.x), design, target


def _fit_real(trial: Any, geometry: dict) -> tuple[float, float]:
    """``D`` and ``rise`` of a real trial, whose hand follows its plan."""
    from scipy.optimize import minimize_scalar

    x, _, _ = _scene(trial)
    t = trial.time_s
    A = geometry["amplitude"]
    if trial.movement_time_s is not None:  # the recording states it
        q = _plan(t, trial.movement_time_s, geometry["via_fraction"])[3]
        return float(trial.movement_time_s), float(q @ x[:, 1] / (q @ q))

    def residual(duration: float) -> float:
        p, *_ = _plan(t, duration, geometry["via_fraction"])
        return float(np.sum((x[:, 0] - A * p) ** 2))

    grid = np.geomspace(*_DURATIONS_S, 120)
    i = int(np.argmin([residual(d) for d in grid]))
    found = minimize_scalar(residual, bounds=(grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]),
                            method="bounded", options={"xatol": 1e-7})
    q = _plan(t, float(found.x), geometry["via_fraction"])[3]
    return float(found.x), float(q @ x[:, 1] / (q @ q))


def _motor(trials: Sequence, geometry: dict) -> tuple[dict[str, Estimate], list[str]]:
    notes: list[str] = []
    ok = [t for t in trials if t.status == "ok" and t.velocity_m_s is not None
          and t.force_n is not None and t.time_s.size > 20]
    durations, rises = [], []
    blocks = []
    for trial in ok:
        if trial.kind == "real":
            d, rise = _fit_real(trial, geometry)
            durations.append(d)
            rises.append(rise)
        else:
            d, design, target = _fit_virtual(trial, geometry)
            durations.append(d)
            blocks.append((design, target))
    out: dict[str, Estimate] = {}
    if blocks:
        n = len(blocks)
        own = blocks[0][0].shape[1] - 3  # each trial's own columns (rise terms, K sag)
        rows = sum(b[0].shape[0] for b in blocks)
        design = np.zeros((rows, 3 + own * n))
        target = np.concatenate([b[1] for b in blocks])
        clusters, at = [], 0
        for j, (d, _) in enumerate(blocks):
            m = d.shape[0]
            design[at:at + m, :3] = d[:, :3]
            design[at:at + m, 3 + own * j:3 + own * (j + 1)] = d[:, 3:]
            clusters.append(slice(at, at + m))
            at += m
        theta, *_ = np.linalg.lstsq(design, target, rcond=None)
        se = clustered_se(design, target - design @ theta, clusters)
        k, b, m_h = theta[:3]
        out.update({"hand_stiffness": Estimate(float(k), float(se[0])),
                    "hand_damping": Estimate(float(b), float(se[1])),
                    "hand_mass": Estimate(float(m_h), float(se[2]))})
        if k > 0:
            rises += list(theta[3::own] / k)
    else:
        notes.append("no virtual trial: hand mass, damping and stiffness not fitted")
    if durations:
        log_d = np.log(durations)
        count = len(durations)
        out["movement_time"] = geometric_mean(durations)
        if count > 1 and len(rises) > 1:
            relative = np.array(rises) / geometry["rise"] - 1.0
            noise = math.sqrt(0.5 * (np.var(log_d, ddof=1) + np.var(relative, ddof=1)))
            dof = (count - 1) + (len(rises) - 1)
            out["motor_noise"] = Estimate(noise, noise / math.sqrt(2 * dof))
    return out, notes


def _answers(trials: Sequence, context: FitContext
             ) -> tuple[dict[str, Estimate], dict[str, Estimate], dict[str, float], list[str]]:
    traits: dict[str, Estimate] = {}
    biases: dict[str, Estimate] = {}
    held: dict[str, float] = {}
    notes: list[str] = []
    by_feature = {q.feature: q for q in context.questions}
    answered = [t for t in trials if t.kind == "virtual" and t.ratings and t.status == "ok"
                and math.isfinite(t.measures.get("effort_ratio", math.nan))
                and t.measures.get("effort_ratio", 0.0) > 0.0]
    load_q = by_feature.get("perceived_load")
    if load_q is not None:
        pairs = [(t.ratings.get(load_q.name), math.log(t.measures["effort_ratio"]))
                 for t in answered if t.ratings.get(load_q.name) is not None]
        y = np.array([a for a, _ in pairs], dtype=float)
        if len(pairs) >= 3 and np.unique(y).size > 1:
            fit = fit_cumulative_probit(y, np.array([x for _, x in pairs]), load_q.scale,
                                        noise_floor=1.0)
            if fit.converged:
                biases[load_q.name] = Estimate(fit.offset, fit.offset_se)
                traits["load_gain"] = Estimate(fit.excess_noise, fit.excess_noise_se)
                if fit.slope > 0:  # the ratio's error is not propagated (correlated parts)
                    traits["effort_weber"] = Estimate(fit.excess_noise / fit.slope, math.nan)
        else:
            notes.append(f"too few or too uniform answers to {load_q.name}: not fitted")
    if by_feature.get("realism") is not None:
        notes.append("realism is not fitted: its perceived distance carries perceptual noise "
                     "inside a nonlinearity, which no closed-form likelihood integrates out "
                     "(a noise-free approximation biased the recovered bias by 2 latent units)")
    return traits, biases, held, notes


def fit_person(person: Any, context: FitContext) -> PersonFit:
    """The carrier's traits of one logged person (see the module docstring): needs the
    protocol's trial parameters (the transfer's geometry) and recordings of this platform."""
    if context.params is None:
        return PersonFit(person.name, {}, notes=("the transfer's geometry is unknown (no "
                                                 "protocol): nothing fitted",))
    recorded = [t for t in person.trials if t.recorded]
    notes: list[str] = []
    if len(recorded) < len(person.trials):
        notes.append("trials not recorded by this platform (CSV) are not fitted")
    geometry = _geometry(context.params)
    motor, more = _motor(recorded, geometry)
    try:
        traits, biases, held, answers = _answers(recorded, context)
    except ValueError as exc:  # answers off the questionnaire's scale, say
        raise LogError(f"{person.name}: the answers cannot be fitted: {exc}") from None
    return PersonFit(person.name, {**motor, **traits}, biases, len(recorded),
                     tuple(notes + more + answers), held)
