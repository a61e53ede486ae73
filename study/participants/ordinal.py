"""Ordinal (cumulative probit) responses on Likert items.

A participant's answer to an item is the category of a latent judgement
``y* = eta + e`` with ``e ~ N(0, 1)``: the answer is ``lo + #{j : y* > c_j}`` for cut-points
``c_1 < ... < c_{k-1}``. This is the cumulative-link model that statsmodels ``OrderedModel``
(``distr="probit"``) fits, so simulated ratings can be analysed by the model that generated them.
"""

from __future__ import annotations

import numpy as np

from study.stats.ordinal_fit import even_cutpoints  # the scale the fits assume

__all__ = ["even_cutpoints", "category_probabilities", "draw_rating", "draw_ratings"]


def category_probabilities(eta: float, cutpoints: np.ndarray) -> np.ndarray:
    """Probability of each category given the latent mean ``eta``.

    Returns
    -------
    numpy.ndarray
        ``len(cutpoints) + 1`` probabilities summing to 1.
    """
    from scipy.special import ndtr  # loaded when an answer is drawn, not to validate

    cdf = ndtr(np.concatenate(([-np.inf], cutpoints, [np.inf])) - eta)
    return np.diff(cdf)


def draw_ratings(eta: np.ndarray, scale: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """Draw one answer per latent mean, on the integer scale ``[lo, hi]``.

    Parameters
    ----------
    eta : numpy.ndarray
        Latent means of the judgements (feature response plus the participant's bias).
    scale : tuple of int
        Lowest and highest answer.
    rng : numpy.random.Generator
        Source of the latent noise, one standard normal draw per element, in C order.

    Returns
    -------
    numpy.ndarray of int
        Same shape as ``eta``.
    """
    lo, hi = scale
    cut = even_cutpoints(hi - lo + 1)
    eta = np.asarray(eta, dtype=float)
    latent = eta + rng.standard_normal(eta.shape)
    return lo + np.searchsorted(cut, latent, side="left")


def draw_rating(eta: float, scale: tuple[int, int], rng: np.random.Generator) -> int:
    """Draw one answer on the integer scale ``[lo, hi]`` (:func:`draw_ratings` for one)."""
    return int(draw_ratings(np.array([eta]), scale, rng)[0])
