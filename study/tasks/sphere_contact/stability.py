"""The predicted passivity of a sphere-contact trial (``study plan --stability``)."""

from __future__ import annotations

from study.devices.redundancy import posture_axis
from study.stability import passivity_margin, wall_impedance
from study.tasks.sphere_contact.params import SphereContactParams

__all__ = ["margins"]


def margins(params: SphereContactParams, hand_damping: float = 0.0) -> dict[str, float]:
    """Colgate's margin of the sphere along its normal at the contact posture, N s/m:
    ``{"sphere": margin}``. The device is the arm at the trial's starting posture, linearised
    along the normal with the redundant joint held (:func:`study.devices.redundancy.posture_axis`:
    the damping its joints give there at high frequency), ``hand_damping`` added."""
    from study.control.chain import ControllerChain
    from study.devices.arm import ArmDevice
    from study.tasks.sphere_contact.loop import contact_posture

    device = ArmDevice(params.device, params.controller.velocity_filter_hz)
    chain = ControllerChain(params.controller, device)
    _, normal, q0, posture = contact_posture(params, device, chain)
    redundant = posture.config.redundant_joint if posture is not None else params.device.joints[0]
    axis = posture_axis(device, q0, normal, redundant)
    T = params.controller.period_s
    env = params.environment
    return {"sphere": passivity_margin(axis.damping + hand_damping, T,
                                       wall_impedance(env.stiffness, env.damping, T))}
