"""Toy reach: the hand moves the 1-DOF handle to a target held by a virtual spring.

The device is the platform's shipped 1-DOF impedance display; the environment is a spring of
stiffness K towards the target, rendered from the measured position.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from study.control.sampling import ControllerConfig
from study.devices.one_dof_config import OneDofDeviceConfig
from study.tasks.contract import TaskSpec
from study.tasks.result import TrialRecord


class ToySpring(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    type: Literal["toy_spring"] = Field(description="Environment kind.")
    stiffness_n_per_m: float = Field(200.0, ge=0, description="Spring towards the target, N/m.")


class ToyReach(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    type: Literal["toy_reach"] = Field(description="Task kind.")
    target_m: float = Field(0.03, description="Target position, m.")
    duration_s: float = Field(0.4, gt=0, description="Trial length, s.")


class ToyParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    device: OneDofDeviceConfig
    controller: ControllerConfig
    environment: ToySpring
    task: ToyReach


FIELDS = (("position_m", "Handle position, m"), ("force_n", "Spring force rendered, N"))
MEASURES = ("final_error_m", "peak_force_n")


def simulate(params: ToyParams, participant, rng: np.random.Generator) -> TrialRecord:
    from study.devices.one_dof import OneDofDevice
    from study.participants.minimum_jerk import minimum_jerk

    period = params.controller.period_s
    n = round(params.task.duration_s / period)
    traits = participant.traits
    device = OneDofDevice(params.device, period, params.controller.velocity_filter_hz,
                          traits["hand_mass"], traits["hand_damping"], traits["hand_stiffness"])
    device.reset(0.0)
    aim = params.task.target_m * (1.0 + 0.05 * rng.standard_normal())
    t = np.arange(n) * period
    target, velocity = minimum_jerk(t, 0.0, aim, traits["movement_time"])
    position, force = np.empty(n), np.empty(n)
    k = params.environment.stiffness_n_per_m
    for i in range(n):
        x, _ = device.sample()
        f = device.saturate(-k * (x - params.task.target_m))
        position[i], force[i] = device.x, f
        device.step(f, target[i], velocity[i])
    measures = {"final_error_m": abs(position[-1] - params.task.target_m),
                "peak_force_n": float(np.max(np.abs(force)))}
    return TrialRecord("ok", params.controller.period_ns,
                       {"position_m": position, "force_n": force}, measures)


TASK = TaskSpec(name="toy_reach", params=ToyParams, device_types=("impedance_1dof",),
                state_topic="/toy/state", state_title="toy.State", state_fields=FIELDS,
                measures=MEASURES, simulate="toy_lab.task:simulate",
                description="reach a spring-held target")
