"""The hand's motor command rebuilt from a logged motion and force: its equilibrium-point
trajectory through its impedance.

A hand modelled as an impedance about a moving equilibrium point (Flash and Hogan 1985) pushes
the handle with ``F = K (x_eq - x) + B (v_eq - v) + M a_eq + f - m_h a``: stiffness ``K``,
damping ``B``, the feedforward mass ``M`` of its internal model (0 without one), a constant
feedforward ``f``, and its own mass ``m_h``. Given the handle's logged motion ``x, v, a`` and
force ``F``, the command is the solution of

    M x_eq'' + B x_eq' + K x_eq = F - f + m_h a + B v + K x =: r,

from rest at the logged start: the equilibrium-point trajectory that Gomi and Kawato (Science
272, 1996; Biol. Cybern. 76, 1997) rebuilt from measured arm motion, force and impedance. Replayed
through the same impedance against the same device it gives back the logged motion; against
another controller, the same command meets different forces.
"""

from __future__ import annotations

import numpy as np

__all__ = ["equilibrium_path", "impedance_drive"]


def impedance_drive(period_s: float, position: np.ndarray, velocity: np.ndarray,
                    force: np.ndarray, hand_mass: float, damping: float,
                    stiffness: float, *, substeps: int | None = None) -> np.ndarray:
    """``r = F + m_h a + B v + K x`` per sample (samples x axes), each term averaged over the
    period from that sample to the next the way the task's loop averages its recorded hand
    force: ``a`` is ``(v_k+1 - v_k) / T``; for a hand inside a continuous plant (``substeps``
    None, the 1-DOF device) ``x`` is the trapezoid ``(x_k + x_k+1) / 2`` and ``v`` the mean
    ``(x_k+1 - x_k) / T``; for a hand whose force is held over each of ``substeps`` sub-steps
    from the state at its start (the arm), ``x`` and ``v`` are the sub-steps' mean start state,
    ``x_k + (S - 1) / (2 S) (x_k+1 - x_k)``. The last sample repeats its predecessor's step."""
    x = np.atleast_2d(np.asarray(position, dtype=float))
    v = np.atleast_2d(np.asarray(velocity, dtype=float))
    x_next = np.vstack([x[1:], x[-1:] + (x[-1:] - x[-2:-1])])
    v_next = np.vstack([v[1:], v[-1:] + (v[-1:] - v[-2:-1])])
    if substeps is None:
        x_mean, v_mean = 0.5 * (x + x_next), (x_next - x) / period_s
    else:
        w = (substeps - 1) / (2.0 * substeps)
        x_mean, v_mean = x + w * (x_next - x), v + w * (v_next - v)
    return (np.asarray(force, dtype=float) + hand_mass * (v_next - v) / period_s
            + damping * v_mean + stiffness * x_mean)


def equilibrium_path(period_s: float, drive: np.ndarray, mass: float, damping: float,
                     stiffness: float, start: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Solve ``M x'' + B x' + K x = r`` with ``r`` held over each period (exact zero-order-hold
    discretisation), from rest at ``start`` (default 0).

    Parameters
    ----------
    period_s : float
        Time between the samples of ``drive``, s.
    drive : numpy.ndarray
        ``r`` per sample (samples x axes), N.
    mass, damping, stiffness : float
        ``M`` (kg, may be 0), ``B`` (N s/m) and ``K`` (N/m); ``B`` and ``K`` not both 0 when
        ``M`` is 0.
    start : numpy.ndarray, optional
        ``x_eq`` at the first sample, m (one per axis).

    Returns
    -------
    position, velocity, acceleration : numpy.ndarray
        ``x_eq``, ``x_eq'`` and ``x_eq''`` at each sample (samples x axes). With these values
        ``M a + B v + K x`` equals ``r`` at every sample, exactly, so a hand model that holds
        them over the period pushes as the log says.
    """
    from scipy.linalg import expm

    r = np.atleast_2d(np.asarray(drive, dtype=float))
    n, axes = r.shape
    x = np.zeros((n, axes))
    v = np.zeros((n, axes))
    a = np.zeros((n, axes))
    x0 = np.zeros(axes) if start is None else np.asarray(start, dtype=float)
    if mass > 0.0:
        system = np.array([[0.0, 1.0], [-stiffness / mass, -damping / mass]])
        block = np.zeros((3, 3))
        block[:2, :2] = system * period_s
        block[1, 2] = period_s / mass
        step = expm(block)
        phi, gamma = step[:2, :2], step[:2, 2]
        state = np.vstack([x0, np.zeros(axes)])  # 2 x axes
        for k in range(n):
            x[k], v[k] = state
            a[k] = (r[k] - damping * v[k] - stiffness * x[k]) / mass
            state = phi @ state + np.outer(gamma, r[k])
        return x, v, a
    if damping > 0.0:
        decay = np.exp(-stiffness * period_s / damping)
        state = x0.copy()
        for k in range(n):
            x[k] = state
            v[k] = (r[k] - stiffness * state) / damping
            if stiffness > 0.0:
                rest = r[k] / stiffness
                state = rest + (state - rest) * decay
            else:
                state = state + v[k] * period_s
        return x, v, a
    if stiffness > 0.0:
        x[:] = r / stiffness
        v[1:] = np.diff(x, axis=0) / period_s
        return x, v, a
    raise ValueError("a hand with no mass, damping or stiffness has no equilibrium point")
