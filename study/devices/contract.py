"""What every simulated device offers a trial loop.

A device is a plant stepped at the controller rate with a held command. Both built-in kinds, the
1-DOF impedance display (:class:`~study.devices.one_dof.OneDofDevice`) and the URDF arm
(:class:`~study.devices.arm.ArmDevice`), read their sensors as a real controller does (encoder
quantisation, a filtered backward-difference velocity) and saturate the command at the motors'
limits. How a step is driven differs with the kind (the 1-DOF plant includes the hand's
impedance, an arm takes joint torques and a hand force), so ``step`` belongs to the kind and the
task that drives it.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

__all__ = ["Device"]


@runtime_checkable
class Device(Protocol):
    """A sampled haptic device (structural type: a class need not inherit from it)."""

    config: Any
    """The device's validated parameters; ``config.type`` names its kind (``impedance_1dof``,
    ``arm``), which a task lists in ``TaskSpec.device_types``."""

    def reset(self, *args: Any, **kwargs: Any) -> None:
        """Put the device at rest at a start state and restart its sensing."""

    def sample(self) -> tuple[Any, Any]:
        """What the controller reads this tick: measured position (encoder-quantised) and
        estimated velocity, in the device's coordinates (m and m/s, or rad and rad/s)."""

    def saturate(self, command: Any) -> Any:
        """The command the motors can deliver (clipped at their limits), N or N m."""
