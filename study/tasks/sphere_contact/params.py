"""Parameters of a sphere-contact trial (light: pydantic only)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from study.control.chain_config import ControllerChainConfig
from study.control.sampling import check_sampling
from study.devices.arm_config import ArmDeviceConfig
from study.environments.virtual_sphere_config import VirtualSphereConfig
from study.quantities import NonNegative, Positive, Real, TimeLimit

__all__ = ["SphereContactTask", "SphereContactParams", "MIN_RATE_HZ"]

MIN_RATE_HZ = 100.0
"""Lowest controller rate of a sphere contact, Hz (estimate: the arm's RK4 step and the wall's
contact dynamics; 003 runs at 1 kHz)."""


class SphereContactTask(BaseModel):
    """The handle reaches the sphere at a contact point and is pressed into it with the hand
    off (003's device-alone Z-width test): the collision is stable or not."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    type: Literal["sphere_contact"] = Field(description="Task kind.")
    contact: tuple[Real, Real] = Field((0.0, 0.0), description=(
        "Azimuth and elevation of the contact point on the sphere, rad (0, 0: the point "
        "nearest the device's base; see study.devices.redundancy.Sphere.contact)."))
    approach_speed: Positive = Field(0.01, le=1.0, description="Speed at which the handle "
                                                               "reaches the surface, m/s.")
    push_n: NonNegative = Field(0.5, description="Constant force pressing the handle into the "
                                                 "sphere, N (the hand off: no impedance).")
    time_limit_s: TimeLimit = Field(4.0, description="Length of the collision, s.")
    guide_stiffness: NonNegative = Field(200.0, description=(
        "Stiffness of a virtual guide that holds the handle on the line through the contact "
        "point along the normal, N/m (estimate: with the hand off, nothing else keeps the free "
        "arm from sliding off the sphere; the linearised Z-width of study.devices.redundancy "
        "holds that motion too)."))
    guide_damping: NonNegative = Field(5.0, description="Damping of the guide, N s/m (estimate).")


class SphereContactParams(BaseModel):
    """Everything a sphere-contact trial needs."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    device: ArmDeviceConfig
    controller: ControllerChainConfig
    environment: VirtualSphereConfig
    task: SphereContactTask

    @model_validator(mode="after")
    def _sampled_and_fitted(self) -> SphereContactParams:
        check_sampling(self.controller.rate_hz, self.task.time_limit_s, MIN_RATE_HZ,
                       "the arm's contact dynamics must be resolved")
        self.controller.check_device(self.device)
        return self
