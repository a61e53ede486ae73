"""Least squares with standard errors robust to residuals correlated within clusters (the
samples of one trial), for the fits of participant models to logs."""

from __future__ import annotations

import numpy as np

__all__ = ["clustered_se"]


def clustered_se(design: np.ndarray, residual: np.ndarray, clusters: list[slice]) -> np.ndarray:
    """Standard errors of a least-squares fit robust to residuals correlated within each
    cluster (Liang and Zeger, Biometrika 73, 1986): the sandwich
    ``(X'X)^-1 (sum_g X_g' r_g r_g' X_g) (X'X)^-1`` with the small-sample factor
    ``G / (G - 1)``.

    Parameters
    ----------
    design : numpy.ndarray
        The design matrix (rows x parameters).
    residual : numpy.ndarray
        The fit's residuals per row.
    clusters : list of slice
        The rows of each cluster.
    """
    bread = np.linalg.pinv(design.T @ design)
    meat = np.zeros_like(bread)
    for rows in clusters:
        score = design[rows].T @ residual[rows]
        meat += np.outer(score, score)
    g = len(clusters)
    scale = g / (g - 1) if g > 1 else 1.0
    return np.sqrt(np.clip(np.diag(scale * bread @ meat @ bread), 0.0, None))
