"""Cumulative-probit regression of Likert answers with the response model's cut-points known.

The simulated participants answer through ``y* = a + b x + s e`` (``e ~ N(0, 1)``), the answer
the category of ``y*`` between cut-points one latent unit apart
(:func:`even_cutpoints`, through which the participant models answer). With the cut-points known, the latent scale
is fixed, so offset ``a``, slope ``b`` and noise ``s`` are all identified (a free-threshold model
such as statsmodels' ``OrderedModel`` identifies only ``b / s`` and ``(c_j - a) / s``, and cannot
place a threshold between categories nobody chose, as happens with a few trials per
participant). The fit maximises the likelihood

    P(answer = k) = Phi((c_k - a - b x) / s) - Phi((c_{k-1} - a - b x) / s)

(McCullagh, J. R. Stat. Soc. B 42, 1980), ``s`` through ``log s``; standard errors come from the
inverse of the observed information (the Hessian of the negative log-likelihood at the optimum,
by finite differences). :func:`fit_cumulative_probit` is checked against ``OrderedModel`` in the
tests, where both identify the same ratios.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ProbitFit", "even_cutpoints", "fit_cumulative_probit"]


def even_cutpoints(n_points: int) -> np.ndarray:
    """Cut-points one latent unit apart, centred on 0, for an ``n_points`` scale.

    For 7 points: ``[-2.5, -1.5, -0.5, 0.5, 1.5, 2.5]``; a neutral judgement (``eta = 0``)
    then lands on the middle category with probability 0.38.
    """
    return np.arange(1, n_points) - n_points / 2.0


@dataclass(frozen=True)
class ProbitFit:
    """Estimates of ``y* = a + b x + s e`` (see the module docstring).

    Attributes
    ----------
    offset, slope, noise : float
        ``a``, ``b`` and ``s`` (latent units; ``b`` per unit of ``x``).
    offset_se, slope_se, noise_se : float
        Their standard errors (NaN where the information is singular).
    n : int
        Answers fitted.
    converged : bool
        Whether the optimiser reported success.
    excess_noise, excess_noise_se : float
        With a noise floor ``f``: ``l`` of ``s = sqrt(f^2 + l^2)`` (at least 0) and its
        standard error; NaN without one.
    """

    offset: float
    slope: float
    noise: float
    offset_se: float
    slope_se: float
    noise_se: float
    n: int
    converged: bool
    excess_noise: float = float("nan")
    excess_noise_se: float = float("nan")


def _noise(theta: np.ndarray, fixed_noise: float | None, floor: float | None) -> float:
    """``s`` from the parameters: held, ``sqrt(floor^2 + l^2)`` or ``exp(log s)``."""
    if fixed_noise is not None:
        return fixed_noise
    if floor is not None:
        return float(np.hypot(floor, theta[2]))
    return float(np.exp(theta[2]))


def _negative_log_likelihood(theta: np.ndarray, x: np.ndarray, lower: np.ndarray,
                             upper: np.ndarray, fixed_noise: float | None,
                             floor: float | None = None) -> float:
    from scipy.special import log_ndtr, ndtr

    a, b = theta[0], theta[1]
    s = _noise(theta, fixed_noise, floor)
    eta = a + b * x
    hi = (upper - eta) / s
    lo = (lower - eta) / s
    # P = Phi(hi) - Phi(lo), computed on the side where it does not cancel
    upper_tail = lo > 0.0
    p = np.where(upper_tail, ndtr(-lo) - ndtr(-hi), ndtr(hi) - ndtr(lo))
    with np.errstate(divide="ignore"):
        logp = np.where(p > 0.0, np.log(np.maximum(p, 1e-300)),
                        np.where(upper_tail, log_ndtr(-lo), log_ndtr(hi)))
    return float(-np.sum(logp))


def fit_cumulative_probit(answers: np.ndarray, x: np.ndarray, scale: tuple[int, int], *,
                          noise: float | None = None, slope: float | None = None,
                          noise_floor: float | None = None) -> ProbitFit:
    """Fit ``a``, ``b`` and ``s`` to answers on the integer ``scale`` given ``x``.

    Parameters
    ----------
    answers : numpy.ndarray
        Answers, integers in ``scale``.
    x : numpy.ndarray
        The covariate of each answer (same length).
    scale : tuple of int
        Lowest and highest answer.
    noise : float, optional
        Hold ``s`` at this value instead of fitting it.
    slope : float, optional
        Hold ``b`` at this value instead of fitting it.
    noise_floor : float, optional
        Fit ``s = sqrt(noise_floor^2 + l^2)`` (the response noise plus a perceptual noise
        ``l``), so that ``s`` never falls below the floor and ``l = 0`` is an ordinary value.

    Raises
    ------
    ValueError
        With fewer than three answers, or answers outside the scale.
    """
    from scipy.optimize import minimize

    y = np.asarray(answers, dtype=float)
    x = np.asarray(x, dtype=float)
    keep = np.isfinite(y) & np.isfinite(x)
    y, x = y[keep], x[keep]
    lo, hi = scale
    if y.size < 3:
        raise ValueError(f"{y.size} answers are too few to fit")
    if ((y < lo) | (y > hi) | (y != np.round(y))).any():
        raise ValueError(f"answers must be whole numbers in [{lo}, {hi}]")
    cut = np.concatenate(([-np.inf], even_cutpoints(hi - lo + 1), [np.inf]))
    k = (y - lo).astype(int)
    lower, upper = cut[k], cut[k + 1]
    spread = float(np.std(x))
    start = np.array([float(np.mean(y) - 0.5 * (lo + hi)), 0.0]
                     + ([] if noise is not None else [0.5] if noise_floor is not None else [0.0]))
    free_slope = slope is None and spread > 0.0  # no covariate variation: no slope to fit
    held = 0.0 if slope is None else float(slope)

    def full(t: np.ndarray) -> np.ndarray:  # (a, b[, log s]) from the free parameters
        return np.concatenate(([t[0]], t[1:2] if free_slope else [held], t[2 if free_slope
                                                                          else 1:]))

    def objective(t: np.ndarray) -> float:
        return _negative_log_likelihood(full(t), x, lower, upper, noise, noise_floor)

    start = np.delete(start, 1) if not free_slope else start
    result = minimize(objective, start, method="BFGS")
    if not result.success:  # BFGS stops on rounding near the optimum: polish without gradients
        result = minimize(objective, result.x, method="Nelder-Mead",
                          options={"xatol": 1e-7, "fatol": 1e-9, "maxiter": 4000})
    hessian = _hessian(objective, result.x)
    try:
        cov = np.linalg.inv(hessian)
        se_free = np.sqrt(np.where(np.diag(cov) > 0.0, np.diag(cov), np.nan))
    except np.linalg.LinAlgError:
        se_free = np.full(result.x.size, np.nan)
    theta = full(result.x)
    se = full(se_free)
    if not free_slope:
        se[1] = np.nan if slope is None else 0.0
    excess, excess_se = float("nan"), float("nan")
    if noise is not None:
        s, s_se = float(noise), 0.0
    elif noise_floor is not None:
        excess, excess_se = abs(float(theta[2])), float(se[2])
        s = _noise(theta, None, noise_floor)
        s_se = float(excess / s * se[2])  # delta method: ds/dl = l / s
    else:
        s = float(np.exp(theta[2]))
        s_se = float(s * se[2])  # delta method
    return ProbitFit(float(theta[0]), float(theta[1]), s, float(se[0]), float(se[1]), s_se,
                     int(y.size), bool(result.success), excess, excess_se)


def _hessian(f, theta: np.ndarray, step: float = 1e-4) -> np.ndarray:
    """Central finite-difference Hessian of ``f`` at ``theta``."""
    n = theta.size
    h = np.zeros((n, n))
    for i in range(n):
        for j in range(i, n):
            ei = np.zeros(n)
            ej = np.zeros(n)
            ei[i] = step
            ej[j] = step
            value = (f(theta + ei + ej) - f(theta + ei - ej) - f(theta - ei + ej)
                     + f(theta - ei - ej)) / (4.0 * step * step)
            h[i, j] = h[j, i] = value
    return h
