"""Parameters of a pick-and-place trial: the sections a protocol writes (light: pydantic only)."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import (BaseModel, ConfigDict, Field, SerializerFunctionWrapHandler, field_validator,
                      model_serializer, model_validator)

from study.control.chain_config import ControllerChainConfig
from study.devices.arm_config import ArmDeviceConfig
from study.environments.pick_place_config import PickPlaceConfig

__all__ = ["PickPlaceTask", "FrictionTrialParams"]


class PickPlaceTask(BaseModel):
    """Carry the object from the start target over the cylinder to the end target, then hold."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    type: Literal["pick_and_place"] = Field(description="Task kind.")
    via_height: float = Field(0.04, gt=0, allow_inf_nan=False, description=(
        "Planned clearance of the object's bottom over the cylinder's top at the apex of the "
        "transfer, m (estimate: 004 gives none; the path's minimum-jerk shape leaves about 2 cm "
        "over the cylinder's edges)."))
    movement_time_range_s: tuple[float, float] = Field((0.8, 3.0), description=(
        "Shortest and longest movement time, s: the participant's pace is clipped to it "
        "(estimate: a comfortable transfer, neither hurried nor dawdling)."))
    hold_s: float = Field(0.5, ge=0, allow_inf_nan=False, description=(
        "Time the object is held on the end target after the movement, s."))
    time_limit_s: float = Field(5.0, gt=0, allow_inf_nan=False, description="Longest trial, s.")
    grasp_height: float = Field(0.01, allow_inf_nan=False, description=(
        "Height of the grasp point (the handle) above the object's centre, m (estimate: with "
        "the default table the handle then starts 1 cm from the device's home height, see "
        "study.environments.pick_place)."))
    plane_offset: float | None = Field(None, allow_inf_nan=False, description=(
        "Position of the transfer plane along its normal (world x), m; null: the handle's at "
        "the device's home posture."))
    guide_stiffness: float = Field(500.0, ge=0, allow_inf_nan=False, description=(
        "Stiffness of the virtual guide that holds the handle in the plane, N/m (estimate; "
        "K T / 2 = 0.25 N s/m at 1 kHz, far below the arm's and the hand's damping, Colgate's "
        "passivity bound)."))
    guide_damping: float = Field(5.0, ge=0, allow_inf_nan=False, description=(
        "Damping of the virtual guide, N s/m (estimate)."))

    @field_validator("movement_time_range_s")
    @classmethod
    def _ordered(cls, v: tuple[float, float]) -> tuple[float, float]:
        lo, hi = v
        if not (0.0 < lo <= hi and math.isfinite(hi)):
            raise ValueError(f"movement_time_range_s must be 0 < shortest <= longest, found "
                             f"{list(v)}")
        return v


class FrictionTrialParams(BaseModel):
    """Everything a trial of the friction study needs, after factor levels and overrides."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    device: ArmDeviceConfig
    controller: ControllerChainConfig
    environment: PickPlaceConfig
    task: PickPlaceTask

    @model_validator(mode="after")
    def _movement_fits_the_time_limit(self) -> FrictionTrialParams:
        if self.task.movement_time_range_s[0] > self.task.time_limit_s:
            raise ValueError(f"task.time_limit_s ({self.task.time_limit_s} s) is shorter than "
                             f"the shortest movement ({self.task.movement_time_range_s[0]} s)")
        return self

    @model_serializer(mode="wrap")
    def _sequences_as_lists(self, handler: SerializerFunctionWrapHandler) -> dict:
        """Dump sequences (the chain, mu, per-joint lists) as lists, as a protocol writes them,
        so that a factor path such as ``controller.chain[1].mu[0]`` indexes the dumped tree."""
        return _as_lists(handler(self))


def _as_lists(value):
    """``value`` with every tuple turned into a list, recursively."""
    if isinstance(value, dict):
        return {k: _as_lists(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_as_lists(v) for v in value]
    return value
