"""001's own evaluation of dynamics cancellation: offline, on a recorded interaction.

001 tested its controller "via simulation in MATLAB using data from actual haptic interactions":
the parameters are estimated by least squares over the recorded run (Eq. 12), and the compensated
transparency of Fig. 7 is "the measured force to the desired force plus the compensated force",
i.e. ``(F_M + f_P_hat) / F_D`` with ``f_P_hat = J^-T (Y psi_hat)`` the force the estimated
manipulator dynamics took from the display (Eq. 4-5: ``f_P = f_D - f_M``). Nothing is fed back:
the estimate is applied to the recorded signals, so the evaluation says how well the model
explains the arm's force error, not whether a controller could cancel it in closed loop (that is
the ``adaptive_cancellation`` stage's test).

An offline evaluation can filter without lag: the encoder angles and the measured torque go
through the same zero-phase low-pass (a fourth-order Butterworth run forwards and backwards), and
the angles are differentiated by central differences. The batch least squares is taken over the
samples away from the filter's edge transients.

001's Eq. 12 as printed is not a batch estimate: ``psi = Y^T (Y Y^T)^-1 tau_P`` is the
right pseudo-inverse of one sample's regressor, so ``Y psi`` returns that sample's ``tau_P``
exactly whatever the model. Applied with Eq. 13's gain ``K_C`` and ``n`` samples late
(:func:`printed_cancellation`), the compensated transparency is ``K_C + (1 - K_C) G_T`` at
``n = 0``, shaped by the lag otherwise: the result then says how 001's unpublished gain, lag and
filter were chosen, not how well the model explains the arm. Which parameter vector a lagged
estimate carries depends on the parametrisation (the minimum norm): here the base parameters in
SI units (:class:`~study.control.regressor.BaseRegressor`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from study.errors import StudyError

__all__ = ["OfflineCancellation", "FilteredChirp", "filter_chirp", "offline_cancellation",
           "batch_cancellation", "printed_cancellation", "MIN_DURATION_S"]

_EDGE_S = 0.5  # s left out at each end: the zero-phase filter's start-up and run-out
MIN_DURATION_S = 4 * _EDGE_S + 0.01
"""The shortest recording the evaluation takes, s (its edges left out twice over, and a few
samples)."""


@dataclass(frozen=True)
class OfflineCancellation:
    """001's offline cancellation of one recorded chirp.

    Attributes
    ----------
    names : tuple of str
        The base parameters (:class:`~study.control.regressor.BaseRegressor`).
    estimate : numpy.ndarray
        Their batch least-squares estimate (Eq. 12).
    truth : numpy.ndarray
        The simulated device's base parameters.
    torque_error : float
        The estimate's torque error relative to the true parameters' torque over the arm's
        reference states (:meth:`~study.control.regressor.BaseRegressor.torque_error`).
    fit_rms_nm : float
        RMS residual of the least squares per joint, N m.
    compensated_force : numpy.ndarray
        ``F_M + f_P_hat`` along the chirp's direction per sample, N.
    """

    names: tuple[str, ...]
    estimate: np.ndarray
    truth: np.ndarray
    torque_error: float
    fit_rms_nm: float
    compensated_force: np.ndarray


def _zero_phase(values: np.ndarray, cutoff_hz: float, rate_hz: float) -> np.ndarray:
    from scipy import signal

    sos = signal.butter(4, cutoff_hz, fs=rate_hz, output="sos")
    return signal.sosfiltfilt(sos, values, axis=0)


@dataclass(frozen=True)
class FilteredChirp:
    """A recorded chirp made ready for 001's evaluations (:func:`filter_chirp`)."""

    regressor: Any
    """The device's :class:`~study.control.regressor.BaseRegressor`."""
    rows: np.ndarray
    """The base regressor at each sample's filtered state, n x joints x r."""
    target: np.ndarray
    """The torque the arm absorbed, filtered, n x joints, N m."""
    stage: np.ndarray
    """The stages' torque around each sample, n x joints, N m."""
    jacobian: np.ndarray
    """The handle's positional Jacobian per sample, n x 3 x joints."""
    measured: np.ndarray
    """``F_M`` along the chirp's direction, n, N."""
    edge: int
    """Samples at each end left out of the least squares (the filter's transients)."""


def filter_chirp(samples: Mapping[str, np.ndarray], rate_hz: float, device,
                 filter_hz: float = 50.0) -> FilteredChirp:
    """The fields of a ``transparency_chirp`` recording filtered zero-phase at ``filter_hz`` and
    taken to the joints (module docstring; arguments and errors as for
    :func:`offline_cancellation`)."""
    from study.control.regressor import BaseRegressor

    n_joints = min(device.n, 3)
    if device.n > 3:
        raise StudyError(f"offline cancellation: {device.config.model} has {device.n} joints; "
                         "the recording holds three")
    names = ([f"encoder_angle_{j}_rad" for j in range(1, n_joints + 1)]
             + [f"motor_torque_{j}_n_m" for j in range(1, n_joints + 1)]
             + [f"stage_torque_{j}_n_m" for j in range(1, n_joints + 1)]
             + [f"sensor_force_{a}_n" for a in "xyz"] + ["measured_force_n"])
    missing = [name for name in names if name not in samples]
    if missing:
        raise StudyError(f"offline cancellation: the recording has no field {missing[0]} (a "
                         "transparency_chirp recording has it)")
    if not 0.0 < filter_hz < rate_hz / 2.0:
        raise StudyError(f"offline cancellation: filter {filter_hz:g} Hz is not below the "
                         f"Nyquist frequency {rate_hz / 2.0:g} Hz")
    q = np.column_stack([samples[f"encoder_angle_{j}_rad"] for j in range(1, n_joints + 1)])
    tau = np.column_stack([samples[f"motor_torque_{j}_n_m"] for j in range(1, n_joints + 1)])
    stage = np.column_stack([samples[f"stage_torque_{j}_n_m"] for j in range(1, n_joints + 1)])
    force = np.column_stack([samples[f"sensor_force_{a}_n"] for a in "xyz"])
    n = q.shape[0]
    edge = int(round(_EDGE_S * rate_hz))
    if n < int(round(MIN_DURATION_S * rate_hz)):
        raise StudyError(f"offline cancellation: {n} samples are too few (at least "
                         f"{MIN_DURATION_S:g} s at {rate_hz:g} Hz)")
    if not (np.isfinite(q).all() and np.isfinite(tau).all() and np.isfinite(force).all()):
        raise StudyError("offline cancellation: the recording holds NaN samples (an unstable "
                         "trial)")
    period = 1.0 / rate_hz
    jac = np.array([device.handle_jacobian(qk) for qk in q])
    # the torque the arm absorbed: the motors' torque minus the handle's force on the hand taken
    # to the joints (001 Eq. 4-5 with the motors' own torques). The command switches at each
    # sample, so around sample k the arm felt the mean of the torques before and after it.
    around = np.vstack([tau[:1], 0.5 * (tau[:-1] + tau[1:])])
    absorbed = around - np.einsum("krj,kr->kj", jac, force)
    q_f = _zero_phase(q, filter_hz, rate_hz)
    qd_f = np.gradient(q_f, period, axis=0)
    qdd_f = np.gradient(qd_f, period, axis=0)
    target = _zero_phase(absorbed, filter_hz, rate_hz)
    reg = BaseRegressor(device)
    rows = np.array([reg.base(a, b, c) for a, b, c in zip(q_f, qd_f, qdd_f)])  # n x joints x r
    stage_around = np.vstack([stage[:1], 0.5 * (stage[:-1] + stage[1:])])
    return FilteredChirp(reg, rows, target, stage_around, jac,
                         np.asarray(samples["measured_force_n"], dtype=float), edge)


def _along(chirp: FilteredChirp, torque: np.ndarray, direction) -> np.ndarray:
    """The handle force ``J^-T tau`` of joint torques ``tau`` (n x joints) along ``direction``, N."""
    force = np.linalg.solve(np.transpose(chirp.jacobian, (0, 2, 1)), torque[..., None])[..., 0]
    return force @ np.asarray(direction, dtype=float)


def offline_cancellation(samples: Mapping[str, np.ndarray], rate_hz: float, device,
                         direction, *, filter_hz: float = 50.0, prior_scale: float = 1.0,
                         prior_sd_nm: float = 0.05,
                         noise_sd_nm: float = 0.005) -> OfflineCancellation:
    """Estimate the arm's base parameters from a recorded chirp by batch least squares and
    apply them to its measured force (001's Fig. 7, dotted line).

    Parameters
    ----------
    samples : mapping of str to numpy.ndarray
        The trial's recorded fields: ``encoder_angle_J_rad``, ``motor_torque_J_n_m`` and
        ``stage_torque_J_n_m`` of joints 1-3, ``sensor_force_A_n`` of x, y, z and
        ``measured_force_n`` (task ``transparency_chirp``).
    rate_hz : float
        Controller rate, Hz.
    device : ArmDevice
        The simulated arm (its model gives the regressor and the true parameters).
    direction : sequence of float
        The chirp's direction (unit vector, world axes).
    filter_hz : float
        Cut-off of the zero-phase low-pass on angles and torques, Hz.
    prior_scale, prior_sd_nm, noise_sd_nm : float
        The a priori model (:meth:`~study.control.regressor.BaseRegressor.a_priori`), its
        uncertainty and the measured torque's noise, N m, as the ``adaptive_cancellation``
        stage takes them: the least squares is regularised towards the a priori model, so that
        the parameters the run does not excite stay there (001's Eq. 12, the minimum-norm
        pseudo-inverse, regularises towards zero instead).

    Raises
    ------
    study.errors.StudyError
        If a field is missing, the run is too short, or the filter's cut-off is not below the
        Nyquist frequency.
    """
    return batch_cancellation(filter_chirp(samples, rate_hz, device, filter_hz), device,
                              direction, prior_scale=prior_scale, prior_sd_nm=prior_sd_nm,
                              noise_sd_nm=noise_sd_nm)


def batch_cancellation(chirp: FilteredChirp, device, direction, *, prior_scale: float = 1.0,
                       prior_sd_nm: float = 0.05,
                       noise_sd_nm: float = 0.005) -> OfflineCancellation:
    """:func:`offline_cancellation` of a chirp already filtered (:func:`filter_chirp`)."""
    reg, rows, n, edge = chirp.regressor, chirp.rows, chirp.rows.shape[0], chirp.edge
    keep = slice(edge, n - edge)
    w = rows[keep].reshape(-1, reg.size)
    y = chirp.target[keep].reshape(-1)
    scale = reg.column_rms
    prior = reg.a_priori(device, prior_scale) * scale
    design = np.vstack([w / scale / noise_sd_nm, np.eye(reg.size) / prior_sd_nm])
    theta, *_ = np.linalg.lstsq(design, np.concatenate([y / noise_sd_nm, prior / prior_sd_nm]),
                                rcond=None)  # Eq. 12, columns normalised, with the prior's rows
    estimate = theta / scale
    fit = float(np.sqrt(np.mean((w @ estimate - y) ** 2)))
    truth = reg.base_parameters(reg.full_parameters(device))
    predicted = rows @ estimate  # n x joints: the estimated manipulator torque
    compensated = chirp.measured + _along(chirp, predicted - chirp.stage, direction)
    return OfflineCancellation(reg.names, estimate, truth, reg.torque_error(estimate, truth),
                               fit, compensated)


def printed_cancellation(chirp: FilteredChirp, direction, lags: Sequence[int]
                         ) -> dict[int, np.ndarray]:
    """001's Eq. 12-13 as printed, applied offline to a recorded chirp: per sample the right
    pseudo-inverse estimate ``psi_k = Y_k^T (Y_k Y_k^T)^-1 tau_P,k`` and the force its
    compensation ``Y_k psi_(k-n)`` adds at the handle, for each lag ``n``.

    ``tau_P`` is the arm's torque the stages did not render (the absorbed torque less the stages',
    filtered as for :func:`offline_cancellation`); ``Y_k`` the base regressor at sample ``k``'s
    filtered state. Eq. 13's gain scales the result: the compensated force is
    ``F_M + K_C f_n``. Before the first estimate (``k < n``) nothing is added.

    Parameters
    ----------
    chirp : FilteredChirp
        The recording, filtered (:func:`filter_chirp`).
    direction : sequence of float
        The chirp's direction (unit vector, world axes).
    lags : sequence of int
        Samples between an estimate and its use (0: the same sample), each at least 0.

    Returns
    -------
    dict of int to numpy.ndarray
        Per lag, ``f_n``: the compensation's force along ``direction`` per sample at ``K_C =
        1``, N.

    Raises
    ------
    study.errors.StudyError
        On a negative lag or one beyond the recording.
    """
    n = chirp.rows.shape[0]
    bad = [lag for lag in lags if isinstance(lag, bool)
           or not (isinstance(lag, (int, np.integer)) and 0 <= lag < n)]
    if bad:
        raise StudyError(f"printed cancellation: lag {bad[0]!r} must be a whole number of "
                         f"samples from 0 to {n - 1}")
    tau_p = chirp.target - chirp.stage
    y = chirp.rows
    gram = np.einsum("kjr,kir->kji", y, y)  # Y Y^T per sample
    psi = np.einsum("kjr,kj->kr", y, np.linalg.solve(gram, tau_p[..., None])[..., 0])  # Eq. 12
    out = {}
    for lag in lags:
        torque = np.zeros_like(tau_p)
        torque[lag:] = np.einsum("kjr,kr->kj", y[lag:], psi[:n - lag])  # Eq. 13's Y psi, late
        out[int(lag)] = _along(chirp, torque, direction)
    return out
