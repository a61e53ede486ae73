"""The lab's own 1-DOF environment: a cushion (a spring and a damper beyond a position, pushing
only) that any 1-DOF task of the platform renders, its wall-reach task included, because it serves
the kind of task those tasks are (``CONTACT_1DOF``)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from study.environments.contract import CONTACT_1DOF, EnvironmentSpec


class CushionConfig(BaseModel):
    """A cushion's parameters (a protocol's ``environment`` section)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    type: Literal["toy_cushion"]
    position: float = Field(0.0, description="Surface of the cushion, m.")
    stiffness: float = Field(500.0, gt=0.0, description="N/m.")
    damping: float = Field(2.0, ge=0.0, description="N s/m.")


class Cushion:
    """One trial's cushion, asked for a force at each controller sample."""

    def __init__(self, config: CushionConfig, period_s: float) -> None:
        self.config = config
        self.proxy_m = 0.0

    def reset(self, handle_position_m: float) -> None:
        self.proxy_m = handle_position_m

    def force(self, x_m: float, v_m_s: float) -> float:
        depth = x_m - self.config.position
        self.proxy_m = min(x_m, self.config.position)
        if depth <= 0.0:
            return 0.0
        return min(0.0, -(self.config.stiffness * depth + self.config.damping * v_m_s))

    def sample_values(self) -> dict[str, float]:
        return {}

    def measures(self) -> dict[str, float]:
        return {}


ENVIRONMENT = EnvironmentSpec("toy_cushion", CushionConfig, "toy_lab.environment:Cushion",
                              CONTACT_1DOF, description="a lab's cushion: a spring and a damper "
                                                        "beyond a position")
