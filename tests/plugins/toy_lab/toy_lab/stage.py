"""A controller stage that adds a constant force on the handle at the port."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from study.control.contract import StageConfig, StageSpec


class ConstantForceConfig(StageConfig):
    stage: Literal["toy_constant_force"] = Field("toy_constant_force", description="Stage kind.")
    force_n: tuple[float, float, float] = Field((0.0, 0.0, 0.0), description="Force, world axes, N.")


class ConstantForce:
    def __init__(self, configs) -> None:
        configs = [configs] if isinstance(configs, ConstantForceConfig) else list(configs)
        self.force = np.array([c.force_n for c in configs], dtype=float)

    @classmethod
    def build(cls, configs, context) -> ConstantForce:
        return cls(configs)

    def reset(self) -> None:
        """No state."""

    def apply(self, tick) -> None:
        tick.f += self.force


STAGE = StageSpec("toy_constant_force", ConstantForceConfig, "toy_lab.stage:ConstantForce",
                  description="constant handle force")
