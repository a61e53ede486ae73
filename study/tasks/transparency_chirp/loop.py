"""The closed loop of one transparency-chirp trial (001's test) on an arm.

Each tick: the encoders are read and the handle's force sensor gives the force of the handle on
the hand, ``F_M``; the controller chain computes its torques (compensation stages; an adaptive
stage also takes ``F_M`` and the torque applied over the last period); the virtual environment's
desired force ``F_D`` (the chirp along its direction plus the virtual springs at the measured
position) is added through the Jacobian, the sum saturated joint by joint; the arm advances with
the hand's reaction ``-F_M`` on its handle. The hand is passive: a grip (spring and damper) from
the handle to a hand that stays where the handle started (its own inertia keeps it still at the
chirp's frequencies; estimate). The trial's measures come from the recorded ``F_D`` and ``F_M``
by :func:`study.stability.transparency.estimate_transparency`.
"""

from __future__ import annotations

import math

import numpy as np

from study.control.chain import ControllerChain
from study.devices.arm import ArmDevice
from study.control.offline_cancellation import offline_cancellation
from study.stability.transparency import estimate_transparency, linear_chirp
from study.tasks.result import TrialRecord
from study.tasks.transparency_chirp.fields import (DESIRED_FIELD, MEASURED_FIELD, MEASURES,
                                                   STATE_FIELDS)
from study.tasks.transparency_chirp.params import TransparencyChirpParams

__all__ = ["simulate", "transparency_measures"]

_ESCAPE_M = 0.3  # a handle this far from its start has diverged
_UNITS = {"damping": "n_m_s_per_rad", "stiffness": "n_m_per_rad"}
"""Unit endings of the recorded joint estimates."""
_GRIP_STEPS = 2
"""Parts of a controller period at which the grip's force is evaluated again (the motors'
torque held; :meth:`~study.devices.arm.ArmDevice.step_in_grip`)."""


def _adaptive(chain: ControllerChain):
    return next((s for s in chain.stages if hasattr(s, "regressor") and hasattr(s, "estimate")),
                None)


def simulate(params: TransparencyChirpParams, participant, rng: np.random.Generator) -> TrialRecord:
    """Simulate one chirp held by ``participant``'s passive grip (its traits ``grip_stiffness``,
    N/m, and ``grip_damping``, N s/m: :mod:`study.participants.passive_grip`); deterministic
    (``rng`` is not used)."""
    ctrl, task, env = params.controller, params.task, params.environment
    grip_k = float(participant.traits["grip_stiffness"])
    grip_b = float(participant.traits["grip_damping"])
    period = ctrl.period_ns * 1e-9
    device = ArmDevice(params.device, ctrl.velocity_filter_hz)
    chain = ControllerChain(ctrl, device)
    adaptive = _adaptive(chain)
    device.reset()
    x0 = device.handle_position()
    u = np.asarray(task.unit_direction)
    n = round(task.duration_s / period)
    chirp = linear_chirp(np.arange(n) * period, task.amplitude_n, task.start_hz, task.end_hz,
                         task.duration_s)
    out = {name: np.full(n, np.nan) for name, _ in STATE_FIELDS}
    truth = names = None
    if adaptive is not None:
        reg = adaptive.regressor
        truth = reg.base_parameters(reg.full_parameters(device))
        names = {name: reg.names.index(name) for name in reg.names}
        joints = list(params.device.joints)[:3]
    resolution = task.sensor_resolution_n
    tau_applied = np.zeros(device.n)
    shown = range(min(device.n, 3))  # the recorded joints' columns, looked up once
    encoder_cols = [out[f"encoder_angle_{j + 1}_rad"] for j in shown]
    motor_cols = [out[f"motor_torque_{j + 1}_n_m"] for j in shown]
    stage_cols = [out[f"stage_torque_{j + 1}_n_m"] for j in shown]
    sensor_cols = [out[f"sensor_force_{axis}_n"] for axis in "xyz"]
    desired, measured = out[DESIRED_FIELD], out[MEASURED_FIELD]
    position, cancellation = out["position_m"], out["cancellation_force_n"]
    estimate_cols = []  # (column, index of the base parameter)
    if adaptive is not None:
        estimate_cols = [(out[f"{kind}_estimate_{j + 1}_{_UNITS[kind]}"], names[f"{kind}.{joint}"])
                         for j, joint in enumerate(joints) for kind in ("damping", "stiffness")
                         if f"{kind}.{joint}" in names]
        estimate_error = out["estimate_error_1"]
    status = "ok"
    x, v = device.handle_motion()  # then the motion after each period's steps, for the next
    for k in range(n):
        q_m, qd_m = device.sample()
        f_true = grip_k * (x - x0) + grip_b * v  # the grip's force on the hand
        f_m = np.round(f_true / resolution) * resolution if resolution > 0.0 else f_true
        command = chain.compute(q_m, qd_m, sensed_force=f_m, applied_torque=tau_applied)
        x_h = np.asarray(command.handle_position)
        v_h = np.asarray(command.handle_velocity)
        f_d = chirp[k] * u - env.stiffness * (x_h - x0) - env.damping * v_h
        jac = np.asarray(command.handle_jacobian)
        tau = device.saturate(command.tau + jac.T @ f_d)
        desired[k] = f_d @ u
        measured[k] = f_m @ u
        position[k] = (x - x0) @ u
        cancellation[k] = (np.asarray(command.force_map) @ command.tau) @ u
        for j in shown:
            encoder_cols[j][k] = q_m[j]
            motor_cols[j][k] = tau[j]
            stage_cols[j][k] = command.tau[j]
        for a in range(3):
            sensor_cols[a][k] = f_m[a]
        if adaptive is not None:
            beta = adaptive.estimate
            estimate_error[k] = reg.torque_error(beta, truth)
            for column, i in estimate_cols:
                column[k] = beta[i]
        device.step_in_grip(tau, x0, grip_k, grip_b, period, _GRIP_STEPS)
        tau_applied = tau
        x, v = device.handle_motion()
        if device.diverged or not np.linalg.norm(x - x0) < _ESCAPE_M:
            status, n = "unstable", k + 1
            out = {name: a[:n] for name, a in out.items()}
            break
    measures = dict.fromkeys(MEASURES, math.nan)
    if status == "ok":
        measures.update(transparency_measures(out, ctrl.rate_hz, task))
        offline = offline_cancellation(out, ctrl.rate_hz, ArmDevice(params.device, None), u,
                                       filter_hz=task.offline_filter_hz)
        measures["offline_bandwidth_hz"] = estimate_transparency(
            out[DESIRED_FIELD], offline.compensated_force, ctrl.rate_hz,
            band_hz=(task.start_hz, task.end_hz), resolution_hz=task.resolution_hz).bandwidth_hz
        measures["offline_estimate_error"] = offline.torque_error
    if adaptive is not None:
        measures["estimate_error"] = float(out["estimate_error_1"][-1])
        measures["estimate_run_error"] = _run_error(reg, adaptive.estimate, truth, out, period)
    measures["max_displacement_m"] = float(np.nanmax(np.abs(out["position_m"])))
    return TrialRecord(status, ctrl.period_ns, out, measures)


def _run_error(reg, estimate: np.ndarray, truth: np.ndarray, samples, period_s: float) -> float:
    """``RMS(Y_b (estimate - truth)) / RMS(Y_b truth)`` over the states the run visited (every
    10th recorded sample; velocities and accelerations of the encoder angles by a cubic
    Savitzky-Golay filter over 31 samples): the estimate's error where it was used."""
    from scipy.signal import savgol_filter

    q = np.column_stack([samples[f"encoder_angle_{j}_rad"] for j in range(1, reg.n + 1)])
    q = q[np.isfinite(q).all(axis=1)]
    if len(q) < 31:
        return math.nan
    qd = savgol_filter(q, 31, 3, deriv=1, delta=period_s, axis=0)
    qdd = savgol_filter(q, 31, 3, deriv=2, delta=period_s, axis=0)
    rows = np.vstack([reg.base(a, b, c) for a, b, c in zip(q[::10], qd[::10], qdd[::10])])
    true = rows @ truth
    return float(np.sqrt(np.mean((rows @ estimate - true) ** 2) / np.mean(true ** 2)))


def transparency_measures(samples, rate_hz: float, task) -> dict[str, float]:
    """The transparency measures of a finished chirp (see
    :data:`~study.tasks.transparency_chirp.fields.MEASURES`)."""
    d, m = samples[DESIRED_FIELD], samples[MEASURED_FIELD]
    est = estimate_transparency(d, m, rate_hz, band_hz=(task.start_hz, task.end_hz),
                                resolution_hz=task.resolution_hz)

    return {"bandwidth_hz": est.bandwidth_hz, "within_band": float(est.within_band),
            "gain_db_at_10hz": est.gain_db(10.0), "gain_db_at_30hz": est.gain_db(30.0),
            "rms_force_error_n": float(np.sqrt(np.mean((d - m) ** 2)))}
