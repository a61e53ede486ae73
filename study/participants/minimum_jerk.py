"""Minimum-jerk point-to-point movement (Flash and Hogan 1985).

The position that minimises the integrated squared jerk between two rest points is
``x(t) = x0 + (x1 - x0) (10 s^3 - 15 s^4 + 6 s^5)`` with ``s = t / D``; it is held at ``x1`` after
the movement time ``D``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["minimum_jerk", "minimum_jerk_profile"]


def minimum_jerk_profile(s: Any) -> tuple[Any, Any, Any]:
    """The normalised minimum-jerk profile ``p(s) = 10 s^3 - 15 s^4 + 6 s^5`` and its first two
    derivatives, at ``s`` clipped to [0, 1] (at rest before and after the movement).

    Parameters
    ----------
    s : float or numpy.ndarray
        Normalised time ``t / D``; a float gives floats (for loops at the controller rate), an
        array gives arrays with the same arithmetic, element by element.

    Returns
    -------
    p, dp, ddp
        ``p(s)``, ``dp/ds`` and ``d2p/ds2`` (multiply by the amplitude and by ``1 / D``,
        ``1 / D^2`` for position, velocity and acceleration).
    """
    if isinstance(s, np.ndarray):
        s = np.clip(s, 0.0, 1.0)
    else:
        s = min(max(s, 0.0), 1.0)
    s2 = s * s  # products only: a float and an array element give the same bits
    return (s2 * s * (10.0 - 15.0 * s + 6.0 * s2), s2 * (30.0 - 60.0 * s + 30.0 * s2),
            s * (60.0 - 180.0 * s + 120.0 * s2))


def minimum_jerk(t_s: np.ndarray, start_m: float, end_m: float,
                 duration_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity of a minimum-jerk movement.

    Parameters
    ----------
    t_s : numpy.ndarray
        Times from movement onset, s.
    start_m, end_m : float
        Start and end positions, m.
    duration_s : float
        Movement time D, s (> 0).

    Returns
    -------
    position_m, velocity_m_s : numpy.ndarray
        Same shape as ``t_s``; before onset the start, after ``D`` the end, at rest.
    """
    # The polynomial of minimum_jerk_profile, evaluated here in power form on arrays: the
    # wall-reach results were produced with it (the product form differs in the last bits).
    s = np.clip(np.asarray(t_s, dtype=float) / duration_s, 0.0, 1.0)
    amplitude = end_m - start_m
    position = start_m + amplitude * (10 * s**3 - 15 * s**4 + 6 * s**5)
    velocity = amplitude / duration_s * (30 * s**2 - 60 * s**3 + 30 * s**4)
    return position, velocity
