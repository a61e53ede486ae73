"""Compensation stages: gravity and the model-based compensation of inertia and viscous
friction of 004 Eq. 4.

Eq. 4 and the axes of ``mu``. 004 writes the compensation torques of its three positioning axes
as ``tau* = d/dt dT/dqd - dT/dq + mu qd_v`` with ``T`` the arm's kinetic energy, and gives ``mu``
per axis in kg/s (Sect. 3.2: ``mu_1 = mu_2 = mu_3 = 3 kg s^-1``). With ``T = 1/2 qd^T M(q) qd``,
the first two terms are exactly ``M(q) qdd + C(q, qd) qd`` (Lagrange; no gravity: ``T`` is kinetic
energy only). :class:`ModelBasedCompensation` computes them in one call of Pinocchio's RNEA on a
copy of the device model with gravity set to zero, ``rnea(q, qd, qdd_hat) = M qdd_hat + C qd``
(rotor armature included), with ``q`` and ``qd`` measured and ``qdd_hat`` estimated: the backward
difference of successive velocity estimates, low-pass filtered (first order, cut-off
``acceleration_filter_hz``, exact discretisation). 004 does not say how it obtains the
acceleration; its lag is stated where a protocol sets the filter (about ``1 / (2 pi f_a)``,
16 ms at 10 Hz, plus the velocity filter's).

The friction term and the unit of ``mu``. Eq. 4 adds ``mu qd_v`` to the joint torques of the
three axes, one coefficient per axis, and the study switches it on axis by axis (Table 1: "mu_1
-0-0" ...): a joint-space term, axis ``i``'s torque from axis ``i``'s velocity. Its unit, kg/s,
is that of a linear damping (N s/m), not of a joint one (N m s/rad): the coefficient is the
damping felt at the handle when that axis alone moves. The reading that keeps both is ``space:
joint_at_handle``, ``tau_i = mu_i |J_i(q)|^2 qd_i`` with ``J_i`` the handle Jacobian's column
``i``: the viscous force ``mu_i`` times the handle velocity axis ``i`` produces, taken back to
that axis (``|J_i|`` is the handle's distance from a revolute axis, its lever). On the Virtuose
model, whose third motor sets the forearm's absolute angle, the three axes move the handle
along three orthogonal world directions near the start posture (sideways, up, forward), so
this reading is close to a Cartesian damper of ``mu_i`` along axis ``i``'s direction
(:func:`handle_damping` gives the matrix at any posture; the README lists it at the start
posture). Two other readings are offered, to be compared through a factor on ``space``:
``space: cartesian`` (the stage's default), ``f = diag(mu) v_h`` along the world axes x, y, z
rendered as ``tau = J^T diag(mu) J qd``, exactly ``mu_i`` on world axis ``i`` and nowhere else
(``mu`` then belongs to world axes, not to the device's axes); and ``space: joint``, ``tau_i =
mu_i qd_i`` with ``mu`` in N m s/rad, which cancels a known joint friction exactly.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from study.control.batching import BatchedStage, as_batch, same_structure, trial_column
from study.control.contract import StageContext
from study.control.tick import Tick, _Model
from study.kernels import kernel

__all__ = ["GravityCompensation", "ModelBasedCompensation", "handle_damping"]

# -- the stages' arithmetic, trial by trial (compiled: a tick's numpy calls would cost more than
# their arithmetic on a few trials) ---------------------------------------------------------

_DAMPING_SPACES = ("joint", "cartesian", "joint_at_handle")


@kernel
def _add_torque(values, gain, tau, part):
    """``gain values`` (per trial) into the command's torques and into one of their parts."""
    for i in range(values.shape[0]):
        for c in range(values.shape[1]):
            t = values[i, c] * gain[i]
            tau[i, c] += t
            part[i, c] += t


@kernel
def _estimate_acceleration(qd, previous, acc, keep, scale, primed):
    """The filtered backward difference of the velocity estimates (once two ticks were seen):
    ``acc = keep acc + scale (qd - previous)``; ``previous`` becomes ``qd``."""
    for i in range(qd.shape[0]):
        for c in range(qd.shape[1]):
            if primed:
                acc[i, c] = acc[i, c] * keep[i] + (qd[i, c] - previous[i, c]) * scale[i]
            previous[i, c] = qd[i, c]


@kernel
def _add_damping(space, jac, mu, qd, v_h, tau, part):
    """Viscous-friction compensation torques (Eq. 4's ``mu`` term) into the command and its
    damping part: ``mu_i qd_i`` (``joint``), ``J^T (mu * v_h)`` (``cartesian``) or
    ``mu_i |J_i|^2 qd_i`` (``joint_at_handle``, ``J_i`` the handle Jacobian's column i); ``space``
    indexes :data:`_DAMPING_SPACES`."""
    for i in range(jac.shape[0]):
        for c in range(jac.shape[2]):
            if space == 0:
                t = mu[i, c] * qd[i, c]
            elif space == 1:
                t = 0.0
                for r in range(3):
                    t += jac[i, r, c] * (mu[i, r] * v_h[i, r])
            else:
                column = 0.0
                for r in range(3):
                    column += jac[i, r, c] * jac[i, r, c]
                t = column * mu[i, c] * qd[i, c]
            tau[i, c] += t
            part[i, c] += t



def handle_damping(jacobian: np.ndarray, mu: Any, space: str) -> np.ndarray:
    """The Cartesian damping the friction term of the compensation puts at the handle.

    The friction term is a joint torque ``tau = D qd`` linear in the joint velocities
    (``D = diag(mu)`` for ``joint``, ``J^T diag(mu) J`` for ``cartesian``, ``diag(mu_i |J_i|^2)``
    for ``joint_at_handle``); at the handle it is felt as the force ``f = J^-T D J^-1 v``.

    Parameters
    ----------
    jacobian : numpy.ndarray
        The handle Jacobian at the posture (3 x 3, world axes by device joints), m/rad.
    mu : sequence of float
        The stage's ``mu`` (kg/s, or N m s/rad for ``joint``).
    space : {"joint", "cartesian", "joint_at_handle"}
        The stage's mapping.

    Returns
    -------
    numpy.ndarray
        The 3 x 3 damping matrix at the handle (world axes), N s/m: the compensation removes
        it from what the hand feels.

    Raises
    ------
    ValueError
        If the Jacobian is not 3 x 3 or singular, or ``space`` is unknown.
    """
    jac = np.asarray(jacobian, dtype=float)
    mu = np.asarray(mu, dtype=float)
    if jac.shape != (3, 3) or mu.shape != (3,):
        raise ValueError(f"handle_damping needs a 3 x 3 handle Jacobian and 3 values of mu, "
                         f"found {jac.shape} and {mu.shape} (an arm with three joints)")
    if np.linalg.cond(jac) > 1e12:
        raise ValueError("handle_damping: the handle Jacobian is singular at this posture "
                         "(the handle cannot move along some direction)")
    if space == "joint":
        joint = np.diag(mu)
    elif space == "cartesian":
        joint = jac.T @ np.diag(mu) @ jac
    elif space == "joint_at_handle":
        joint = np.diag(mu * (jac ** 2).sum(axis=0))
    else:
        raise ValueError(f"unknown space {space!r} (known: {', '.join(_DAMPING_SPACES)})")
    inverse = np.linalg.inv(jac)
    return inverse.T @ joint @ inverse


class GravityCompensation(BatchedStage):
    """``tau = gain g(q)`` from the device model, at the measured angles.

    Parameters
    ----------
    configs : GravityCompensationConfig or sequence of them
        Stage parameters, one per trial of the batch.
    model : object
        The chain's model workspace.
    """

    @classmethod
    def build(cls, configs: Any, context: StageContext) -> GravityCompensation:
        """The stage of a chain (:class:`~study.control.contract.StageSpec`)."""
        return cls(configs, context.model)

    def __init__(self, configs: Any, model: _Model) -> None:
        configs, self._single = as_batch(configs)
        self.config = configs[0]
        self._m = model
        self._gain = np.array([c.gain for c in configs], dtype=float)

    def reset(self) -> None:
        """No state."""

    def apply(self, w: Tick) -> None:
        """Add the gravity torques of this tick to the command (``rnea(q, 0, 0) = g(q)``)."""
        m = self._m
        g = m.rnea(m.pool, w.theta, m.zero, m.zero)
        if not m.identity:
            g = g @ m.s
        _add_torque(g, self._gain, w.tau, w.tau_gravity)


class ModelBasedCompensation(BatchedStage):
    """Compensation of the arm's inertia and viscous friction, 004 Eq. 4.

    ``tau = inertia_gain M(q) qdd_hat + C(q, qd) qd + friction term``, the friction term
    according to ``space`` (see the module docstring); ``M`` includes the rotor armature.
    ``qdd_hat`` is the backward difference of successive velocity estimates through a first-order
    low-pass, ``qdd_hat += a ((qd(n) - qd(n-1)) / T - qdd_hat)`` with ``a = 1 - exp(-2 pi f_a
    T)``; it is zero until two ticks were seen and lags the true acceleration by about
    ``1 / (2 pi f_a)`` plus the velocity filter's lag. Through that lag the compensated arm
    keeps its inertia at high frequency and loses the fraction ``inertia_gain`` of it at low
    frequency (all of it with the default 1, as Eq. 4 is written).

    Parameters
    ----------
    configs : ModelBasedCompensationConfig or sequence of them
        Stage parameters, one per trial of the batch (the same ``space``).
    model : object
        The chain's model workspace.
    period_s : float
        Controller period T, s.
    """

    @classmethod
    def build(cls, configs: Any, context: StageContext) -> ModelBasedCompensation:
        """The stage of a chain (:class:`~study.control.contract.StageSpec`)."""
        return cls(configs, context.model, context.period_s)

    def __init__(self, configs: Any, model: _Model, period_s: float) -> None:
        configs, self._single = as_batch(configs)
        same_structure(configs)
        config = self.config = configs[0]
        n = model.n
        size = 3 if config.space == "cartesian" else n
        for c in configs:
            if len(c.mu) != size:
                axes = "world axes x, y, z" if config.space == "cartesian" else "device joints"
                raise ValueError(f"model_based_compensation: mu has {len(c.mu)} values for "
                                 f"{size} {axes} (space {config.space!r})")
        self._m = model
        self._mu = np.array([c.mu for c in configs], dtype=float)
        self._damping = bool(self._mu.any())
        self._gain = trial_column([c.inertia_gain for c in configs])
        self._unit_gain = bool(np.all(self._gain == 1.0))
        self._coriolis = trial_column([c.coriolis for c in configs])
        self._all_coriolis = bool(np.all(self._coriolis == 1.0))
        self._inertial = bool(np.any(self._gain > 0.0) or np.any(self._coriolis > 0.0))
        alpha = -np.expm1(-2.0 * math.pi * trial_column([c.acceleration_filter_hz for c in configs])
                          * period_s)
        self._keep = (1.0 - alpha)[:, 0]
        self._scale = (alpha / period_s)[:, 0]
        self._ones = np.ones(len(configs))
        self._space_code = _DAMPING_SPACES.index(config.space)
        trials = len(configs)
        self._acc = np.zeros((trials, n))
        self._previous = np.zeros((trials, n))
        self._primed = False

    @property
    def acceleration(self) -> np.ndarray:
        """Filtered acceleration estimate ``qdd_hat``, rad/s^2 (a copy)."""
        return self._view(self._acc).copy()

    def reset(self) -> None:
        """Forget the acceleration estimate."""
        self._acc.fill(0.0)
        self._primed = False

    def apply(self, w: Tick) -> None:
        """Add this tick's compensation torques to the command."""
        qd, acc = w.qd, self._acc
        _estimate_acceleration(qd, self._previous, acc, self._keep, self._scale, self._primed)
        self._primed = True
        if self._inertial:
            m = self._m
            a = acc if self._unit_gain else acc * self._gain
            v = w.theta_d if self._all_coriolis else w.theta_d * self._coriolis
            if m.identity:
                t = m.rnea(m.kinetic_pool, w.theta, v, a)
            else:
                t = m.rnea(m.kinetic_pool, w.theta, v, a @ m.s.T) @ m.s
            _add_torque(t, self._ones, w.tau, w.tau_inertia)
        if self._damping:
            _add_damping(self._space_code, w.jac, self._mu, qd, w.v_h, w.tau, w.tau_damping)


