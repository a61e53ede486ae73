"""The predicted passivity of a pick-and-place trial's coupling (``study plan --stability``)."""

from __future__ import annotations

from study.devices.axes import WORLD_DIRECTIONS, arm_handle_axis
from study.stability import passivity_margin, wall_impedance
from study.tasks.pick_and_place.params import FrictionTrialParams

__all__ = ["margins"]


def margins(params: FrictionTrialParams, hand_damping: float = 0.0) -> dict[str, float]:
    """Colgate's margin of the impedance the chain's couplings render at the handle, per world
    axis, N s/m: ``{"coupling x": ..., "coupling y": ..., "coupling z": ...}``, with
    ``hand_damping`` (N s/m, at the handle) added to the device's when a hand holds it.

    The couplings' springs and dampers (:meth:`~study.control.contract.StageConfig.rendered_impedance`,
    summed) are taken against a held object, the worst case of a coupling to a free one, plus
    the task's guide along the plane normal (world x). The device is the arm's handle along the
    axis, linearised at home (:func:`study.devices.axes.arm_handle_axis`: the damping its joints
    give there). An estimate: the arm's axes are coupled and its posture moves.
    """

    T = params.controller.period_s
    K = B = 0.0
    for stage in params.controller.chain:
        rendered = stage.rendered_impedance(params.environment.object_mass)
        if rendered is not None:
            K, B = K + rendered[0], B + rendered[1]
    out = {}
    for axis in WORLD_DIRECTIONS:
        k, b = K, B
        if axis == "x":  # the guide holds the handle in the transfer plane (normal: world x)
            k, b = k + params.task.guide_stiffness, b + params.task.guide_damping
        damping = arm_handle_axis(params.device, axis).damping + hand_damping
        out[f"coupling {axis}"] = (passivity_margin(damping, T, wall_impedance(k, b, T))
                                   if damping > 0 else -(k * T / 2 + b))
    return out
