"""Parameters of a wall-reach trial: the sections a protocol writes (light: pydantic only)."""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator

from study.control.sampling import MOVEMENT_RATE_HZ, ControllerConfig, check_sampling
from study.devices.one_dof_config import OneDofDeviceConfig
from study.environments.contract import CONTACT_1DOF
from study.environments.registry import environments_of
from study.quantities import Duration, KeyProblem, Real, TimeLimit

__all__ = ["WallReachTask", "TrialParams", "WallReachEnvironment"]

_ENVIRONMENTS = tuple(spec.config for spec in environments_of(CONTACT_1DOF))
WallReachEnvironment = Annotated[
    Union[_ENVIRONMENTS],  # type: ignore[valid-type]
    Field(discriminator="type"),
]
"""Any environment registered for the task, told apart by its ``type`` key."""


class WallReachTask(BaseModel):
    """Reach from ``start`` toward a target beyond the wall, then hold."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    type: Literal["wall_reach"] = Field(description="Task kind.")
    start: Real = Field(-0.05, description="Start position of the handle, m (within the "
                                           "device's travel, before the wall).")
    target: Real = Field(0.01, description="Mean reach target (beyond the wall surface), m "
                                           "(within the device's travel).")
    hold_s: Duration = Field(1.0, description="Time the push is held after the reach, s.")
    time_limit_s: TimeLimit = Field(3.0, description="Longest trial, s.")


class TrialParams(BaseModel):
    """Everything a trial needs, after factor levels and overrides are applied."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    device: OneDofDeviceConfig
    controller: ControllerConfig
    environment: WallReachEnvironment
    task: WallReachTask

    @field_validator("task")
    @classmethod
    def _start_outside_wall(cls, task: WallReachTask, info: ValidationInfo) -> WallReachTask:
        environment = info.data.get("environment")
        if environment is not None and task.start >= environment.position:
            raise ValueError(f"start ({task.start} m) must lie before the wall surface "
                             f"environment.position ({environment.position} m)")
        return task

    @model_validator(mode="after")
    def _within_travel_and_sampled(self) -> TrialParams:
        travel = self.device.travel
        for where, x in (("task.start", self.task.start), ("task.target", self.task.target),
                         ("environment.position", self.environment.position)):
            if abs(x) >= travel:
                raise KeyProblem(where, f"{x} m lies outside the device's travel "
                                        f"(device.travel: |x| < {travel} m)")
        check_sampling(self.controller.rate_hz, self.task.time_limit_s, MOVEMENT_RATE_HZ,
                       "the participant's reach must be sampled")
        check_rate = getattr(self.environment, "check_rate", None)  # an environment with timing
        if check_rate is not None:
            try:
                check_rate(self.controller.rate_hz)
            except KeyProblem as problem:
                raise KeyProblem(f"environment.{problem.key}", problem.message) from None
        return self


