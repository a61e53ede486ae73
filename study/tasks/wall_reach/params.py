"""Parameters of a wall-reach trial: the sections a protocol writes (light: pydantic only)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator

from study.control.sampling import ControllerConfig
from study.devices.one_dof_config import OneDofDeviceConfig
from study.environments.virtual_wall_config import VirtualWallConfig

__all__ = ["WallReachTask", "TrialParams"]


class WallReachTask(BaseModel):
    """Reach from ``start`` toward a target beyond the wall, then hold."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    type: Literal["wall_reach"] = Field(description="Task kind.")
    start: float = Field(-0.05, description="Start position of the handle, m.")
    target: float = Field(0.01, description="Mean reach target (beyond the wall surface), m.")
    hold_s: float = Field(1.0, ge=0, description="Time the push is held after the reach, s.")
    time_limit_s: float = Field(3.0, gt=0, description="Longest trial, s.")


class TrialParams(BaseModel):
    """Everything a trial needs, after factor levels and overrides are applied."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    device: OneDofDeviceConfig
    controller: ControllerConfig
    environment: VirtualWallConfig
    task: WallReachTask

    @field_validator("task")
    @classmethod
    def _start_outside_wall(cls, task: WallReachTask, info: ValidationInfo) -> WallReachTask:
        environment = info.data.get("environment")
        if environment is not None and task.start >= environment.position:
            raise ValueError(f"start ({task.start} m) must lie before the wall surface "
                             f"environment.position ({environment.position} m)")
        return task


