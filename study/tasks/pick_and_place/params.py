"""Parameters of a pick-and-place trial: the sections a protocol writes (light: pydantic only)."""

from __future__ import annotations

from typing import Literal

from pydantic import (BaseModel, ConfigDict, Field, SerializerFunctionWrapHandler, field_validator,
                      model_serializer, model_validator)

from study.control.chain_config import ControllerChainConfig
from study.control.sampling import MOVEMENT_RATE_HZ, check_sampling
from study.devices.arm_config import ArmDeviceConfig
from study.environments.pick_place_config import PickPlaceConfig
from study.param_paths import as_tree
from study.quantities import (MAX_TRIAL_S, Duration, KeyProblem, NonNegative, Positive, Real,
                              TimeLimit)

__all__ = ["PickPlaceTask", "FrictionTrialParams"]


class PickPlaceTask(BaseModel):
    """Carry the object from the start target over the cylinder to the end target, then hold."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    type: Literal["pick_and_place"] = Field(description="Task kind.")
    via_height: Positive = Field(0.04, description=(
        "Planned clearance of the object's bottom over the cylinder's top at the apex of the "
        "transfer, m (estimate: 004 gives none; the path's minimum-jerk shape leaves about 2 cm "
        "over the cylinder's edges)."))
    movement_time_range_s: tuple[Positive, Positive] = Field((0.8, 3.0), description=(
        "Shortest and longest movement time, s: the participant's pace is clipped to it "
        "(estimate: a comfortable transfer, neither hurried nor dawdling)."))
    hold_s: Duration = Field(0.5, description=(
        "Time the object is held on the end target after the movement, s."))
    release_s: Duration = Field(0.2, description=(
        "Time over which the hand hands the object's weight to the table once the movement "
        "has set it down, s: the feedforward support of the object falls smoothly "
        "(minimum-jerk) from its weight to zero, starting at the planned touchdown (estimate: "
        "people unload a grasped object onto a support within a few tenths of a second after "
        "contact, Johansson and Westling 1984; 0 keeps the weight held through the hold, as "
        "before the set-down was modelled; longer than hold_s, the trial ends while the hand "
        "still holds part of it)."))
    time_limit_s: TimeLimit = Field(5.0, description="Longest trial, s.")
    grasp_height: Real = Field(0.01, description=(
        "Height of the grasp point (the handle) above the object's centre, m (estimate: with "
        "the default table the handle then starts 1 cm from the device's home height, see "
        "study.environments.pick_place)."))
    plane_offset: Real | None = Field(None, description=(
        "Position of the transfer plane along its normal (world x), m; null: the handle's at "
        "the device's home posture."))
    guide_stiffness: NonNegative = Field(500.0, description=(
        "Stiffness of the virtual guide that holds the handle in the plane, N/m (estimate; "
        "K T / 2 = 0.25 N s/m at 1 kHz, far below the arm's and the hand's damping, Colgate's "
        "passivity bound)."))
    guide_damping: NonNegative = Field(5.0, description=(
        "Damping of the virtual guide, N s/m (estimate)."))

    @field_validator("movement_time_range_s")
    @classmethod
    def _ordered(cls, v: tuple[float, float]) -> tuple[float, float]:
        lo, hi = v
        if not (0.0 < lo <= hi <= MAX_TRIAL_S):
            raise ValueError(f"movement_time_range_s must be 0 < shortest <= longest <= "
                             f"{MAX_TRIAL_S} s, found {list(v)}")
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
            raise KeyProblem("task.time_limit_s", f"{self.task.time_limit_s} s is shorter than "
                                                  f"the shortest movement "
                                                  f"({self.task.movement_time_range_s[0]} s)")
        check_sampling(self.controller.rate_hz, self.task.time_limit_s,
                       MOVEMENT_RATE_HZ, "the participant's transfer must be sampled")
        self.controller.check_device(self.device)
        return self

    @model_serializer(mode="wrap")
    def _sequences_as_lists(self, handler: SerializerFunctionWrapHandler) -> dict:
        """Dump sequences (the chain, mu, per-joint lists) as lists, as a protocol writes them,
        so that a factor path such as ``controller.chain[1].mu[0]`` indexes the dumped tree."""
        return as_tree(handler(self))
