"""Joint-space stiffness limits of a multi-joint arm and their Cartesian consequence (003).

Each joint, taken as a 1-DOF device, is passive for a virtual stiffness ``K_i < 2 b_i / T``
(Colgate's bound with no virtual damping; Eq. 11 of ``003_477622b73940a82c.txt``, which finds
41, 29 and 7 N m/rad for joints of damping 0.0205, 0.0145 and 0.0035 N m s at T = 1 ms). A
Cartesian wall of stiffness ``k`` along the unit normal ``n`` loads the joints with the stiffness
matrix ``k J' n n' J``, whose diagonal is ``k (n . J_i)^2`` (``J_i``: column i of the handle's
positional Jacobian). Asking every diagonal element to stay within its joint's limit gives the
largest wall a posture renders joint by joint:

    k_max(n) = min_i  K_i / (n . J_i)^2 .

(The off-diagonal coupling is left out: the joint-by-joint reading of 003, an estimate.) The
joint with the smallest ratio is the critical joint of that posture and direction (003: the
elbow). ``2 b_i / T`` is the limit of an ideal loop; :func:`study.devices.axes.arm_joint_limits`
takes each joint's exact loop limit instead, with the arm's actuators.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from study.errors import StudyError
from study.stability.passivity import check_period

__all__ = ["joint_stiffness_limits", "cartesian_stiffness_limit"]


def joint_stiffness_limits(damping: Sequence[float], T: float) -> np.ndarray:
    """``2 b_i / T`` per joint, N m/rad, from the joints' physical damping ``b_i`` (N m s/rad)."""
    T = check_period(T)
    b = np.asarray(damping, dtype=float)
    if b.ndim != 1 or not np.all(np.isfinite(b)) or np.any(b < 0):
        raise StudyError(f"joint damping must be finite values >= 0, found {list(np.ravel(b))}")
    return 2.0 * b / T


def cartesian_stiffness_limit(jacobian: np.ndarray, limits: Sequence[float],
                              direction: Sequence[float]) -> tuple[float, int]:
    """The largest wall stiffness along ``direction`` that keeps every joint within its limit.

    Parameters
    ----------
    jacobian : array_like, 3 x n
        Positional Jacobian of the handle at the posture, m/rad.
    limits : sequence of float
        Joint stiffness limits, N m/rad (:func:`joint_stiffness_limits`).
    direction : sequence of float
        The wall's normal (normalised here).

    Returns
    -------
    k_max : float
        N/m (infinite when no joint moves the handle along ``direction``).
    critical : int
        Index of the joint that sets it (-1 when none does).
    """
    J = np.asarray(jacobian, dtype=float)
    n = np.asarray(direction, dtype=float)
    if J.ndim != 2 or J.shape[0] != 3 or n.shape != (3,) or not np.linalg.norm(n) > 0:
        raise StudyError("expected a 3 x n Jacobian and a non-zero 3-vector direction")
    lever = (n / np.linalg.norm(n)) @ J  # n . J_i, m/rad
    K = np.asarray(limits, dtype=float)
    if K.shape != lever.shape:
        raise StudyError(f"{K.size} limits for {lever.size} joints")
    with np.errstate(divide="ignore"):
        ratios = np.where(np.abs(lever) > 1e-12, K / lever**2, np.inf)
    critical = int(np.argmin(ratios))
    return (float(ratios[critical]), critical if np.isfinite(ratios[critical]) else -1)
