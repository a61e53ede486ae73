"""A device seen along one axis as a linear 1-DOF plant: what a Z-width simulates.

* the 1-DOF device: its mass, damping, encoder and force limit;
* an arm's **joint** (the other joints held, as 003 tests each joint as a 1-DOF device): the
  joint's diagonal inertia at the posture ``M_ii(q)`` (rotor armature included), its damping plus
  viscous friction, its spring, encoder and torque limit;
* an arm's **handle** along a world direction ``n`` at the posture, linearised: the
  operational-space mass ``1 / (n' J M^-1 J' n)``, the damping the joints' dampers give along
  ``n`` (``1 / (n' J Bq^-1 J' n)``, 0 if a joint that moves the handle along ``n`` has none),
  the largest handle step of one encoder count (``max_i |n' J_i| res_i``) and the largest force
  every joint can give (``min_i tau_i / |n' J_i|``). An estimate: the posture is frozen and the
  axes' coupling dropped.

A hand holding the handle adds its endpoint mass, damping and stiffness (mapped to a joint
through the handle Jacobian's column, ``|J_i|^2``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from study.errors import StudyError
from study.stability.joint_limits import cartesian_stiffness_limit, joint_stiffness_limits
from study.stability.zwidth import Axis, high_frequency_damping, stability_boundary

__all__ = ["Hand", "actuators", "one_dof_axis", "arm_joint_axis", "arm_handle_axis", "arm_joint_limits",
           "WORLD_DIRECTIONS"]

WORLD_DIRECTIONS = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


class Hand(NamedTuple):
    """The endpoint impedance of a hand on the handle (SI units)."""

    mass: float
    damping: float
    stiffness: float


def one_dof_axis(config, hand: Hand | None = None) -> Axis:
    """The 1-DOF device (:class:`~study.devices.one_dof_config.OneDofDeviceConfig`)."""
    h = hand or Hand(0.0, 0.0, 0.0)
    return Axis(config.model, config.mass + h.mass, config.damping + h.damping, h.stiffness,
                config.encoder_resolution, config.force_limit, "m")


def actuators(config) -> dict:
    """An arm's actuators (:class:`~study.devices.arm_config.ArmDeviceConfig`) as an axis's
    ``delay_samples`` and ``amplifier_s`` (the lag's time constant, s)."""
    return {"delay_samples": config.command_delay_samples,
            "amplifier_s": config.amplifier_time_constant_s}


def _arm(config, model_dir):
    from study.devices.arm import ArmDevice

    device = ArmDevice(config, None, model_dir=model_dir)
    q = np.asarray(config.home, dtype=float)
    return device, q, device.mass_matrix(q), device.handle_jacobian(q)


def arm_joint_axis(config, joint: str, hand: Hand | None = None, model_dir=None) -> Axis:
    """Joint ``joint`` of an arm (:class:`~study.devices.arm_config.ArmDeviceConfig`) at its home
    posture, the other joints held."""
    if joint not in config.joints:
        raise StudyError(f"{config.model} has no joint {joint!r} (joints: {', '.join(config.joints)})")
    _, _, M, J = _arm(config, model_dir)
    return _joint_axis(config, config.joints.index(joint), M, J, hand)


def _joint_axis(config, i: int, M: np.ndarray, J: np.ndarray, hand: Hand | None) -> Axis:
    """Joint ``i`` of the arm with mass matrix ``M`` and handle Jacobian ``J`` at a posture."""
    h = hand or Hand(0.0, 0.0, 0.0)
    lever = float(J[:, i] @ J[:, i])  # m^2/rad^2
    return Axis(f"{config.model} {config.joints[i]}", float(M[i, i]) + h.mass * lever,
                config.damping[i] + config.viscous_friction[i] + h.damping * lever,
                config.stiffness[i] + h.stiffness * lever, config.encoder_resolution[i],
                config.torque_limit[i], "rad", **actuators(config))


def arm_handle_axis(config, direction: str, hand: Hand | None = None, model_dir=None) -> Axis:
    """An arm's handle along world ``direction`` (``x``, ``y`` or ``z``) at its home posture,
    linearised (see the module docstring)."""
    n = np.asarray(WORLD_DIRECTIONS[direction])
    _, _, M, J = _arm(config, model_dir)
    reach = J.T @ n  # per joint: n . J_i, the handle speed along n per joint rate, m/rad
    mass = 1.0 / float(reach @ np.linalg.solve(M, reach))
    damping_q = np.asarray(config.damping) + np.asarray(config.viscous_friction)
    moving = np.abs(reach) > 1e-12
    damping = high_frequency_damping(M, np.diag(damping_q), reach)
    resolution = float(np.max(np.abs(reach) * np.asarray(config.encoder_resolution)))
    force = float(np.min(np.asarray(config.torque_limit)[moving] / np.abs(reach[moving])))
    h = hand or Hand(0.0, 0.0, 0.0)
    return Axis(f"{config.model} handle {direction}", mass + h.mass, damping + h.damping,
                h.stiffness, resolution, force, "m", **actuators(config))


def arm_joint_limits(config, period_s: float, model_dir=None) -> dict:
    """003's joint-space limits of an arm and their Cartesian consequence at its home posture:
    ``{"joints": [...], "limits": [...] (N m/rad), "passivity": [...] (N m/rad), "cartesian":
    {axis: {"K_max": N/m, "critical": joint}}}`` (:mod:`study.stability.joint_limits`).

    ``limits`` are each joint's exact stability limit at B = 0 (:func:`stability_boundary` of
    its loop, the others held, with the arm's actuators; 0 where no stiffness is stable): what
    003 measured joint by joint.
    ``passivity`` is 003's reading of them, ``K < 2 b / T``, which the exact limit meets on
    ideal actuators (to the inertia's small part) and not with a command delay or lag."""

    _, _, M, J = _arm(config, model_dir)
    damping = np.asarray(config.damping) + np.asarray(config.viscous_friction)
    zero = np.array([0.0])
    limits = np.array([stability_boundary(_joint_axis(config, i, M, J, None), period_s, zero)[0]
                       for i in range(len(config.joints))])
    limits = np.nan_to_num(limits, nan=0.0)  # no K > 0 stable (an undamped joint): 0
    cartesian = {}
    for name, n in WORLD_DIRECTIONS.items():
        k, i = cartesian_stiffness_limit(J, limits, n)
        cartesian[name] = {"K_max": k if np.isfinite(k) else None,
                           "critical": config.joints[i] if i >= 0 else None}
    return {"joints": list(config.joints), "limits": limits.tolist(),
            "passivity": joint_stiffness_limits(damping, period_s).tolist(),
            "cartesian": cartesian}
