"""Parameters of virtual springs that hold the handle at its start (light: pydantic only)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from study.quantities import NonNegative

__all__ = ["VirtualSpringsConfig"]


class VirtualSpringsConfig(BaseModel):
    """Isotropic virtual springs (and dampers) from the handle to its start position: the
    coupling impedance of 001's transparency test, "a means of constraining the operating
    manipulator during the interaction" (001: 50 N/m)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    type: Literal["virtual_springs"] = Field(description="Environment kind.")
    stiffness: NonNegative = Field(50.0, description="Stiffness of the springs, N/m (001).")
    damping: NonNegative = Field(0.0, description="Damping on the measured handle velocity, "
                                                  "N s/m (001: none).")
