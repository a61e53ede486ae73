"""Parameters of a transparency-chirp trial (light: pydantic only)."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from study.control.chain_config import ControllerChainConfig
from study.control.offline_cancellation import MIN_DURATION_S
from study.control.sampling import check_sampling
from study.devices.arm_config import ArmDeviceConfig
from study.environments.virtual_springs_config import VirtualSpringsConfig
from study.quantities import KeyProblem, NonNegative, Positive, Real, TimeLimit

__all__ = ["TransparencyChirpTask", "TransparencyChirpParams", "MIN_RATE_HZ"]

MIN_RATE_HZ = 100.0
"""Lowest controller rate of the test, Hz (the arm's RK4 step; 001's chirp needs more: its top
frequency must lie below the Nyquist frequency)."""


class TransparencyChirpTask(BaseModel):
    """001's transparency test: a force chirp rendered on the device held by a passive hand."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    type: Literal["transparency_chirp"] = Field(description="Task kind.")
    amplitude_n: Positive = Field(4.0, le=100.0, description="Amplitude of the chirp, N (001).")
    start_hz: NonNegative = Field(0.0, description="Chirp frequency at the start, Hz (001: 0).")
    end_hz: Positive = Field(100.0, description="Chirp frequency at the end, Hz (001: 100); "
                                                "below the controller's Nyquist frequency.")
    duration_s: TimeLimit = Field(30.0, description="Length of the linear ramp, s (001: 30).")
    direction: tuple[Real, Real, Real] = Field(
        (0.5773502691896258, 0.5773502691896258, 0.5773502691896258), description=(
            "Direction of the chirp force at the handle, world axes (normalised; estimate: 001 "
            "does not give it; the diagonal moves every joint, which the adaptive estimate "
            "needs to see each parameter)."))
    sensor_resolution_n: NonNegative = Field(0.0, le=1.0, description=(
        "Resolution of the handle's force sensor, N (0: exact; estimate for a small six-axis "
        "sensor: a few mN)."))
    resolution_hz: Positive = Field(1.0, le=10.0, description=(
        "Frequency resolution of the transparency estimate, Hz (Welch segments of "
        "1 / resolution_hz s)."))
    offline_filter_hz: Positive = Field(50.0, description=(
        "Cut-off of the zero-phase low-pass of 001's offline evaluation of the cancellation "
        "(study.control.offline_cancellation), Hz (estimate: half the chirp's top; the offline "
        "bandwidth follows it)."))

    @model_validator(mode="after")
    def _rising_chirp(self) -> TransparencyChirpTask:
        if not self.end_hz > self.start_hz:
            raise KeyProblem("end_hz", f"{self.end_hz:g} Hz must exceed start_hz "
                                       f"{self.start_hz:g} Hz (a rising chirp)")
        if math.hypot(*self.direction) < 1e-9:
            raise KeyProblem("direction", "must not be the zero vector")
        if self.duration_s * self.resolution_hz < 2.0:
            raise KeyProblem("duration_s", f"{self.duration_s:g} s holds fewer than two "
                                           f"segments of 1/resolution_hz = "
                                           f"{1.0 / self.resolution_hz:g} s")

        if self.duration_s < MIN_DURATION_S:
            raise KeyProblem("duration_s", f"{self.duration_s:g} s is shorter than the "
                                           f"{MIN_DURATION_S:g} s 001's offline evaluation "
                                           "needs")
        return self

    @property
    def unit_direction(self) -> tuple[float, float, float]:
        """The chirp's direction, normalised."""
        norm = math.hypot(*self.direction)
        return tuple(c / norm for c in self.direction)  # type: ignore[return-value]


class TransparencyChirpParams(BaseModel):
    """Everything a transparency-chirp trial needs."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    device: ArmDeviceConfig
    controller: ControllerChainConfig
    environment: VirtualSpringsConfig
    task: TransparencyChirpTask

    @model_validator(mode="after")
    def _sampled_and_fitted(self) -> TransparencyChirpParams:
        ctrl = self.controller
        try:
            check_sampling(ctrl.rate_hz, self.task.duration_s, MIN_RATE_HZ,
                           "the arm's dynamics must be resolved")
        except KeyProblem as problem:
            key = "task.duration_s" if problem.key.startswith("task.") else problem.key
            raise KeyProblem(key, problem.message) from None
        nyquist = ctrl.rate_hz / 2.0
        if not self.task.offline_filter_hz < nyquist:
            raise KeyProblem("task.offline_filter_hz", f"{self.task.offline_filter_hz:g} Hz is "
                                                       f"not below the Nyquist frequency "
                                                       f"{nyquist:g} Hz")
        if not self.task.end_hz < nyquist:
            raise KeyProblem("task.end_hz", f"{self.task.end_hz:g} Hz is not below the Nyquist "
                                            f"frequency {nyquist:g} Hz of controller.rate_hz "
                                            f"{ctrl.rate_hz:g}")
        if len(self.device.joints) != 3:
            raise KeyProblem("device.model", f"{self.device.model} has "
                                             f"{len(self.device.joints)} joints; the chirp test "
                                             "records and evaluates three (001's PHANTOM)")
        self.controller.check_device(self.device)
        return self
