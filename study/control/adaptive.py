"""Adaptive cancellation of the arm's own dynamics, 001 Eq. 7-13.

001 estimates the parameters ``psi`` of the manipulator torque ``tau_P = Y(q, qd, qdd) psi`` by
least squares, "assuming that errors in force output are due to the manipulator dynamics", and
feeds the estimate forward: ``tau_C = tau_D + K_C Y psi_hat`` (Eq. 13). Without compensation its
Eq. 4-5 give the target as ``J^T (f_D - f_M)``; with the feed-forward acting, the torque the arm
itself absorbed is the applied motor torque minus the torque of the force measured at the handle,
``tau_P = tau - J^T F_M`` (the same thing when ``tau = J^T f_D``), and that is the target here.

The estimate is the arm's base parameters (:class:`~study.control.regressor.BaseRegressor`),
updated each tick by recursive least squares with an exponential forgetting factor ``lambda =
exp(-T / memory_s)`` (:class:`RecursiveLeastSquares`). It forgets towards the a priori model
rather than towards nothing, so that directions the motion does not excite return to the prior
instead of drifting. The regressor and the measured torque go through one third-order low-pass,
``estimation_filter_hz``: the encoder angles' filtered value and first two derivatives fill the
regressor, and the measured torque's filtered value is the target. All three are states of the
same filter, so both sides are delayed alike and the lag does not bias the estimate. The
regression runs one tick behind, on the previous sample, with the mean of the torques before and
after it, which is the value the zero-order hold applied around that sample.

The feed-forward is separate. It evaluates the regressor at the current measured state, with the
acceleration from the backward difference of the velocity estimate through a first-order
low-pass (``acceleration_filter_hz``). That acceleration lags the true one by about ``1 / (2 pi
f_a)`` plus the velocity filter's lag, which sets how far up in frequency the cancellation holds
and how much of it (``gain``) stays stable.

The estimate starts from an a priori model, the device's rigid bodies and rotors (URDF inertias
and armature) times ``prior_scale``, with no joint friction, damping or stiffness: what a CAD
model knows and what the joints hide.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from study.control.batching import BatchedStage, as_batch
from study.control.contract import StageContext
from study.control.regressor import BaseRegressor, device_regressor
from study.control.tick import Tick
from study.devices.rigid_tree import cholesky_solve
from study.kernels import kernel

__all__ = ["AdaptiveCancellation", "RecursiveLeastSquares"]


class RecursiveLeastSquares:
    """Recursive least squares with exponential forgetting towards a prior, in information form.

    After ``k`` observations ``y_j = phi_j theta + e_j`` the estimate minimises
    ``sum_j lambda^(k-j) |y_j - phi_j theta|^2 + |theta - theta_0|^2_W`` with the prior's weight
    ``W = sum lambda^j (1 - lambda) W_0 + lambda^k W_0``, i.e. the prior's information ``W_0 =
    P_0^-1`` is forgotten no faster than it is renewed: where the data carry no information
    (directions the motion does not excite) the estimate returns to the prior instead of drifting,
    and the covariance cannot wind up. With ``lambda = 1`` this is the batch least squares of all
    observations regularised by the prior, exactly. The information matrix and vector are kept and
    the normal equations solved each update (Cholesky): the covariance form of RLS loses its
    positive definiteness in rounding once some directions are known far better than others.

    Parameters
    ----------
    initial : numpy.ndarray
        Prior estimate ``theta_0`` (r values).
    covariance : numpy.ndarray
        Prior covariance ``P_0`` (r x r, positive definite).
    forgetting : float
        ``lambda`` in (0, 1]: the weight of the past per update.
    """

    def __init__(self, initial: np.ndarray, covariance: np.ndarray, forgetting: float) -> None:
        if not 0.0 < forgetting <= 1.0:
            raise ValueError(f"forgetting factor {forgetting} must lie in (0, 1]")
        self.forgetting = float(forgetting)
        self._prior_information = np.linalg.inv(np.asarray(covariance, dtype=float))
        self._prior_vector = self._prior_information @ np.asarray(initial, dtype=float)
        self.information = self._prior_information.copy()
        self.vector = self._prior_vector.copy()
        self.estimate = np.array(initial, dtype=float)

    @property
    def covariance(self) -> np.ndarray:
        """The estimate's covariance (in units of the observations' noise variance)."""
        return np.linalg.inv(self.information)

    def update(self, phi: np.ndarray, y: np.ndarray) -> None:
        """Take one observation ``y = phi @ theta + noise`` (``phi``: outputs x r)."""
        from scipy.linalg import cho_factor, cho_solve

        lam = self.forgetting
        renew = 1.0 - lam
        info, vec = self.information, self.vector
        info *= lam
        info += renew * self._prior_information
        info += phi.T @ phi
        vec *= lam
        vec += renew * self._prior_vector
        vec += phi.T @ y
        # (no finiteness check per tick: a non-finite observation makes the estimate and then
        # the torques non-finite, and the trial ends as diverged)
        self.estimate = cho_solve(cho_factor(info, check_finite=False), vec, check_finite=False)


class _StateVariableFilter:
    """A critically damped third-order low-pass ``H(s) = w^3 / (s + w)^3`` on ``channels``
    signals, exactly discretised (the input held over each period). Its three states are a
    signal's filtered value and first and second derivatives (``H x``, ``s H x``, ``s^2 H x``), all
    without feed-through: so the regressor's angles, velocities and accelerations and the
    filtered torque (the same filter's first state) are delayed alike, sample for sample."""

    def __init__(self, cutoff_hz: float, period_s: float, channels: int) -> None:
        from scipy.linalg import expm

        w = 2.0 * math.pi * cutoff_hz
        big = np.zeros((4, 4))
        big[0, 1] = big[1, 2] = 1.0
        big[2, :3] = (-w ** 3, -3.0 * w * w, -3.0 * w)
        big[2, 3] = w ** 3
        e = expm(big * period_s)
        self._a, self._b = e[:3, :3], e[:3, 3]
        self.state = np.zeros((3, channels))  # value, first and second derivative

    def reset(self, value: np.ndarray) -> None:
        """Start at rest at ``value``."""
        self.state[0] = value
        self.state[1:] = 0.0

    def step(self, value: np.ndarray) -> None:
        """Take the next input sample (held over the period to come)."""
        self.state = self._a @ self.state + np.outer(self._b, value)


class AdaptiveCancellation(BatchedStage):
    """``tau += gain (Y_b(q, qd, qdd_hat) - Y_b(q, 0, 0)) beta_hat + static_gain Y_b(q, 0, 0)
    beta_hat`` with ``beta_hat`` estimated online (:mod:`study.control.adaptive`).

    001's Eq. 13 has one gain ``K_C`` per joint for all of ``Y psi_hat``. Its static part (gravity
    and the joint springs, ``Y(q, 0, 0) psi``) depends on the measured angles alone and is
    cancelled with its own gain (1 by default); the gain on the dynamic part (inertia, Coriolis,
    damping) is the one the acceleration estimate's lag limits: the inertia cancelled through a
    lagging acceleration acts as negative damping, which a stiff grip turns into oscillation.

    Parameters
    ----------
    configs : AdaptiveCancellationConfig or sequence of them
        Stage parameters, one per trial.
    context : StageContext
        The chain's context (its model's device gives the regressor and the a priori model).
    """

    @classmethod
    def build(cls, configs: Any, context: StageContext) -> AdaptiveCancellation:
        """The stage of a chain (:class:`~study.control.contract.StageSpec`)."""
        return cls(configs, context)

    def __init__(self, configs: Any, context: StageContext) -> None:
        configs, self._single = as_batch(configs)
        self.configs = configs
        self.config = configs[0]
        device = context.model.device
        self.regressor = reg = BaseRegressor(device)
        period = self._period = context.period_s
        self._priors = [reg.a_priori(device, c.prior_scale) for c in configs]
        self._scale = reg.column_rms
        self._forgetting = [math.exp(-period / c.memory_s) for c in configs]
        self._keep = np.array([math.exp(-2.0 * math.pi * c.acceleration_filter_hz * period)
                               for c in configs])
        self._gain = np.array([c.gain for c in configs])
        self._static_gain = np.array([c.static_gain for c in configs])
        trials, n = len(configs), reg.n
        self._zero = np.zeros(n)
        self._angles = [_StateVariableFilter(c.estimation_filter_hz, period, n) for c in configs]
        self._torques = [_StateVariableFilter(c.estimation_filter_hz, period, n)
                         for c in configs]
        self._previous_qd = np.zeros((trials, n))
        self._qdd = np.zeros((trials, n))
        self._last_q = np.zeros((trials, n))
        self._last_sensed = np.zeros((trials, n))
        self._last_tau = np.zeros((trials, n))
        self._kernel = None
        if reg.kernel_arguments is not None:  # the tick's arithmetic in one kernel per trial
            r = reg.size
            full = reg.full(self._zero, self._zero, self._zero)  # (its constant columns)
            self._kernel = (reg.kernel_arguments, reg.independent.astype(np.int64),
                            (full, np.zeros(n), np.zeros(n), np.zeros((3, n)), np.zeros((n, r)),
                             np.zeros(n), np.zeros((r, r)), np.zeros(r), np.zeros(r),
                             np.zeros(n), np.zeros(n), reg.kernel_work()))
        self.reset()

    def reset(self) -> None:
        """Back to the a priori model; forget the filters."""
        r = self.regressor.size
        # observations are divided by the torque's noise (apply), so the prior's covariance is
        # its own: the prior weighs 1 / initial_sd^2 against each observation's 1 / noise^2
        self._rls = [RecursiveLeastSquares(prior * self._scale,
                                           np.eye(r) * c.initial_sd_nm ** 2, lam)
                     for prior, c, lam in zip(self._priors, self.configs, self._forgetting)]
        self._ticks = 0
        for a in (self._previous_qd, self._qdd, self._last_q, self._last_sensed,
                  self._last_tau):
            a.fill(0.0)

    @property
    def estimate(self) -> np.ndarray:
        """Base-parameter estimate ``beta_hat`` (a copy; per trial in a batch), in the units of
        :attr:`~study.control.regressor.BaseRegressor.names`."""
        values = np.array([rls.estimate / self._scale for rls in self._rls])
        return self._view(values)

    def apply(self, w: Tick) -> None:
        """Update the estimate from the last period and add this tick's feed-forward."""
        first = self._ticks == 0
        self._ticks += 1
        if not w.has_sensor:
            raise ValueError("adaptive_cancellation needs the handle force sensor")
        if self._kernel is None:
            self._apply_in_python(w, first)
            return
        regressor, independent, work = self._kernel
        for i, rls in enumerate(self._rls):
            angles, torques, config = self._angles[i], self._torques[i], self.configs[i]
            _adaptive_tick(*regressor, independent, self._scale, self._ticks, first, config.adapt,
                           config.noise_sd_nm, self._period, self._keep[i], self._gain[i],
                           self._static_gain[i], w.q[i], w.qd[i], w.jac[i], w.f_sensor[i],
                           w.tau_applied[i], self._last_q[i], self._last_sensed[i],
                           self._last_tau[i], self._previous_qd[i], self._qdd[i], angles._a,
                           angles._b, angles.state, torques._a, torques._b, torques.state,
                           rls.information, rls.vector, rls._prior_information,
                           rls._prior_vector, rls.forgetting, rls.estimate, w.tau[i], *work)

    def _apply_in_python(self, w: Tick, first: bool) -> None:
        """:meth:`apply` for an arm whose joints the regressor's kernel does not implement."""
        reg = self.regressor
        for i, rls in enumerate(self._rls):
            q, qd = w.q[i], w.qd[i]
            # The torque switches at each sample: around sample k-1 the arm felt the mean of the
            # torques before and after it. The regression therefore runs one tick behind, on
            # sample k-1's angles and sensor with that mean torque (in phase to the sample).
            sensed = -w.jac[i].T @ w.f_sensor[i]
            angles, torques = self._angles[i], self._torques[i]
            if self._ticks == 2:
                angles.reset(self._last_q[i])
                torques.reset(0.5 * (self._last_tau[i] + w.tau_applied[i]) + self._last_sensed[i])
            elif self._ticks > 2:
                angles.step(self._last_q[i])
                torques.step(0.5 * (self._last_tau[i] + w.tau_applied[i]) + self._last_sensed[i])
                if self.configs[i].adapt:
                    phi = reg.base(*angles.state) / self._scale
                    noise = self.configs[i].noise_sd_nm
                    rls.update(phi / noise, torques.state[0] / noise)
            self._last_q[i] = q
            self._last_sensed[i] = sensed
            self._last_tau[i] = w.tau_applied[i]
            raw = np.zeros_like(qd) if first else (qd - self._previous_qd[i]) / self._period
            self._previous_qd[i] = qd
            keep = self._keep[i]
            self._qdd[i] = keep * self._qdd[i] + (1.0 - keep) * raw
            beta = rls.estimate / self._scale
            static = reg.base(q, self._zero, self._zero) @ beta
            dynamic = reg.base(q, qd, self._qdd[i]) @ beta - static
            w.tau[i] += self._gain[i] * dynamic + self._static_gain[i] * static


@kernel
def _filter_step(a, b, state, value, scratch):
    """:meth:`_StateVariableFilter.step` in place: ``state = a @ state + outer(b, value)``."""
    for r in range(3):
        for j in range(state.shape[1]):
            scratch[r, j] = (a[r, 0] * state[0, j] + a[r, 1] * state[1, j]
                             + a[r, 2] * state[2, j]) + b[r] * value[j]
    for r in range(3):
        for j in range(state.shape[1]):
            state[r, j] = scratch[r, j]


@kernel
def _base_torque(full, independent, beta, out):
    """``Y_b beta`` of the full regressor ``full``'s independent columns into ``out``, N m."""
    for j in range(full.shape[0]):
        t = 0.0
        for c in range(independent.shape[0]):
            t += full[j, independent[c]] * beta[c]
        out[j] = t


@kernel
def _adaptive_tick(parent, rotation0, translation0, axis, gravity, s, independent, scale, ticks,
                   first, adapt, noise, period, keep, gain, static_gain, q, qd, jac, f_sensor,
                   tau_applied, last_q, last_sensed, last_tau, previous_qd, qdd, a_angles,
                   b_angles, angles, a_torques, b_torques, torques, information, vector,
                   prior_information, prior_vector, forgetting, estimate, tau, full, zero, held,
                   scratch, phi, target, chol, y, beta, static, dynamic, regressor_work):
    """One trial's :meth:`AdaptiveCancellation.apply` (the Python of
    :meth:`AdaptiveCancellation._apply_in_python`, step for step): the filters, the recursive
    least squares (:meth:`RecursiveLeastSquares.update`, the normal equations by Cholesky) and
    the feed-forward added to ``tau``, with the regressor of
    :func:`~study.control.regressor.device_regressor`. Arrays are updated in place; ``full``
    (its constant columns set), ``held``, ``scratch``, ``phi``, ``target``, ``chol``, ``y``,
    ``beta``, ``static``, ``dynamic`` and ``regressor_work`` are work space (nothing is
    allocated per tick),
    ``zero`` zeros."""
    n = q.shape[0]
    r = independent.shape[0]
    if ticks == 2:
        for j in range(n):
            angles[0, j] = last_q[j]
            angles[1, j] = 0.0
            angles[2, j] = 0.0
            torques[0, j] = 0.5 * (last_tau[j] + tau_applied[j]) + last_sensed[j]
            torques[1, j] = 0.0
            torques[2, j] = 0.0
    elif ticks > 2:
        _filter_step(a_angles, b_angles, angles, last_q, scratch)
        for j in range(n):
            held[j] = 0.5 * (last_tau[j] + tau_applied[j]) + last_sensed[j]
        _filter_step(a_torques, b_torques, torques, held, scratch)
        if adapt:
            device_regressor(parent, rotation0, translation0, axis, gravity, s, angles[0],
                             angles[1], angles[2], full, regressor_work)
            for j in range(n):
                for c in range(r):
                    phi[j, c] = full[j, independent[c]] / scale[c] / noise
                target[j] = torques[0, j] / noise
            renew = 1.0 - forgetting
            for a in range(r):
                for c in range(r):
                    t = 0.0
                    for j in range(n):
                        t += phi[j, a] * phi[j, c]
                    information[a, c] = (information[a, c] * forgetting
                                         + renew * prior_information[a, c]) + t
                t = 0.0
                for j in range(n):
                    t += phi[j, a] * target[j]
                vector[a] = (vector[a] * forgetting + renew * prior_vector[a]) + t
            cholesky_solve(information, vector, chol, y, estimate)
    for j in range(n):
        sensed = 0.0
        for c in range(3):
            sensed += jac[c, j] * f_sensor[c]
        last_q[j] = q[j]
        last_sensed[j] = -sensed
        last_tau[j] = tau_applied[j]
        raw = 0.0 if first else (qd[j] - previous_qd[j]) / period
        previous_qd[j] = qd[j]
        qdd[j] = keep * qdd[j] + (1.0 - keep) * raw
    for c in range(r):
        beta[c] = estimate[c] / scale[c]
    device_regressor(parent, rotation0, translation0, axis, gravity, s, q, zero, zero, full,
                     regressor_work)
    _base_torque(full, independent, beta, static)
    device_regressor(parent, rotation0, translation0, axis, gravity, s, q, qd, qdd, full,
                     regressor_work)
    _base_torque(full, independent, beta, dynamic)
    for j in range(n):
        dynamic[j] -= static[j]
        tau[j] += gain * dynamic[j] + static_gain * static[j]
