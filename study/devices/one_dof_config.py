"""Parameters of a 1-DOF impedance-type device."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["OneDofDeviceConfig"]


class OneDofDeviceConfig(BaseModel):
    """Parameters of a 1-DOF impedance-type device (SI units).

    The defaults live in ``device_models/one_dof.yaml`` together with their sources.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    model: str = Field(description="Name of the device model file in device_models/.")
    type: str = Field("impedance_1dof", description="Device kind; only impedance_1dof here.")
    mass: float = Field(gt=0, description="Moving mass m of the handle, kg.")
    damping: float = Field(ge=0, description="Physical viscous damping b, N s/m.")
    encoder_resolution: float = Field(gt=0, description="Handle travel per encoder count, m.")
    force_limit: float = Field(gt=0, description="Largest motor force, N (saturation).")
    travel: float = Field(gt=0, description="Half range of handle travel, m; beyond it the "
                                            "simulation is declared diverged.")
