"""The closed loop of one wall-reach trial.

Each controller tick: the encoder is read and the velocity estimated, the environment computes the
force to render, the amplifier saturates it, and the continuous plant (device plus the hand
holding it) advances one period with the motor force and the hand's equilibrium point held.
"""

from __future__ import annotations

import numpy as np
import scipy.signal  # noqa: F401  the trial's vibration feature filters with it: loaded with the
# loop, so that worker processes forked from a fork server that preloads the loop have it

from study.devices.one_dof import OneDofDevice
from study.environments.registry import environment_spec
from study.participants.perception import wall_features
from study.participants.synthetic import SyntheticParticipant
from study.tasks.result import TrialRecord
from study.tasks.wall_reach.fields import STATE_FIELDS
from study.tasks.wall_reach.params import TrialParams

__all__ = ["simulate"]

_SPEED_LIMIT_M_S = 10.0  # far beyond any hand movement: a handle this fast has diverged


def simulate(params: TrialParams, participant: SyntheticParticipant,
             rng: np.random.Generator) -> TrialRecord:
    """Simulate one trial: its samples and measures (the participant answers from them, see
    :meth:`~study.participants.synthetic.SyntheticParticipant.rate`).

    Parameters
    ----------
    params : TrialParams
        Device, controller, environment and task of this trial.
    participant : SyntheticParticipant
        Who performs it: its ``reach`` gives the hand's equilibrium point, and a participant
        with ``pushes`` (a logged force-driven hand) adds that force to the hand's.
    rng : numpy.random.Generator
        The trial's own generator: the reach's motor noise (the answers' perceptual noise comes
        after, from the same generator).
    """
    ctrl, task = params.controller, params.task
    period_s = ctrl.period_ns * 1e-9
    t_max = round(task.time_limit_s / period_s)
    t = np.arange(t_max) * period_s
    hand_target, hand_velocity, movement_time = participant.reach(t, task.start, task.target, rng)
    pushes = getattr(participant, "pushes", None)  # a hand that pushes beyond its impedance
    push = pushes(t, task.start, task.target) if pushes is not None else None
    push_n = [0.0] * t_max if push is None else push.tolist()  # one list, no branch per tick
    n = round((movement_time + task.hold_s) / period_s)
    status = "ok"
    if n > t_max:
        n, status = t_max, "time_limit"

    traits = participant.traits
    device = OneDofDevice(params.device, period_s, ctrl.velocity_filter_hz, traits["hand_mass"],
                          traits["hand_damping"], traits["hand_stiffness"])
    spec = environment_spec(params.environment.type)
    wall = spec.build(params.environment, period_s)
    device.reset(task.start)
    wall.reset(task.start)
    wall_x = params.environment.position
    travel = params.device.travel

    out = {name: np.empty(n) for name, _ in STATE_FIELDS + spec.state_fields}
    pos, vel, xm, ve = out["position_m"], out["velocity_m_s"], out["measured_position_m"], out["estimated_velocity_m_s"]
    hand_f, cmd, motor, pen, proxy = (out["hand_force_n"], out["command_force_n"], out["motor_force_n"],
                                      out["penetration_m"], out["proxy_m"])
    out["hand_target_m"][:] = hand_target[:n]
    targets, target_v = hand_target.tolist(), hand_velocity.tolist()
    for k in range(n):
        x_true, v_true = device.x, device.v
        x_meas, v_est = device.sample()
        f_cmd = wall.force(x_meas, v_est)
        f_motor = device.saturate(f_cmd)
        pos[k], vel[k], xm[k], ve[k] = x_true, v_true, x_meas, v_est
        cmd[k], motor[k], pen[k], proxy[k] = f_cmd, f_motor, x_true - wall_x, wall.proxy_m
        for name, value in wall.sample_values().items():
            out[name][k] = value
        hand_f[k] = device.step(f_motor, targets[k], target_v[k], push_n[k])
        if not (abs(device.x - task.start) < travel and abs(device.v) < _SPEED_LIMIT_M_S):
            status, n = "unstable", k + 1
            out = {name: a[:n] for name, a in out.items()}
            break
    saturated = np.abs(out["command_force_n"]) > params.device.force_limit
    features = wall_features(out["hand_force_n"], out["penetration_m"], out["velocity_m_s"],
                             period_s, saturated)
    measures = {**features._asdict(), "movement_time_s": movement_time, **wall.measures()}
    return TrialRecord(status, ctrl.period_ns, out, measures)
