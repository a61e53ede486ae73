"""Parameters of the virtual wall and its optional virtual coupling."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["CouplingConfig", "VirtualWallConfig"]


class CouplingConfig(BaseModel):
    """Virtual coupling between the handle and the wall proxy."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    stiffness: float = Field(ge=0, description="Coupling spring K_c, N/m (0: a pure damper).")
    damping: float = Field(ge=0, description="Coupling damper B_c, N s/m.")


class VirtualWallConfig(BaseModel):
    """A wall at ``position`` facing the handle that approaches it from below (negative x)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    type: Literal["virtual_wall"] = Field(description="Environment kind.")
    position: float = Field(0.0, description="Wall surface, m.")
    stiffness: float = Field(ge=0, description="Wall stiffness K, N/m.")
    damping: float = Field(ge=0, description="Wall damping B, N s/m.")
    coupling: CouplingConfig | None = Field(
        None, description="Virtual coupling; null renders the wall directly on the handle.")
