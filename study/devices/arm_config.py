"""Parameters of a multi-joint arm, read from its ``device_models/NAME.yaml`` sidecar."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, StrictInt, model_validator

from study.quantities import NonNegative, Positive, Real

__all__ = ["ArmDeviceConfig", "load_arm_config"]


_PER_JOINT = ("viscous_friction", "damping", "stiffness", "rest_angle", "armature", "torque_limit",
              "encoder_resolution", "home")


class ArmDeviceConfig(BaseModel):
    """Parameters of a multi-joint arm (SI units), read from a ``device_models/NAME.yaml`` sidecar.

    Per-joint lists follow the order of ``joints``. The sidecar files give the source of every
    number.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    model: str = Field(description="Name of the device model file in device_models/.")
    type: Literal["arm"] = Field("arm", description="Device kind; 'arm' for a URDF arm.")
    urdf: str = Field(min_length=1, description="URDF file of the arm, relative to the sidecar's "
                                                "folder.")
    handle_frame: str = Field(min_length=1, description="URDF frame at the point the hand holds; "
                                                        "its origin is the handle position.")
    joints: tuple[str, ...] = Field(min_length=1, description="URDF joints turned by the motors, "
                                                              "in the order of the device's joint "
                                                              "coordinates q.")
    coupled_joints: dict[str, dict[str, Real]] = Field(
        default_factory=dict,
        description="URDF joints of a closed loop that no motor turns: joint angle = sum of "
                    "coefficient x device joint angle, {joint: {device_joint: coefficient}}.")
    gravity: tuple[Real, Real, Real] = Field(
        (0.0, 0.0, -9.81), description="Gravity in the URDF world frame, m/s^2.")
    viscous_friction: tuple[NonNegative, ...] = Field(
        description="Viscous friction of each joint's bearings and transmission, N m s/rad.")
    damping: tuple[NonNegative, ...] = Field(description="Joint damping, N m s/rad (adds to "
                                                          "viscous_friction).")
    stiffness: tuple[NonNegative, ...] = Field(description="Joint stiffness about rest_angle, "
                                                            "N m/rad.")
    rest_angle: tuple[Real, ...] = Field(description="Angle at which each joint spring is "
                                                        "relaxed, rad.")
    armature: tuple[NonNegative, ...] = Field(description="Rotor inertia reflected to the joint, "
                                                           "eta^2 J_m, kg m^2.")
    torque_limit: tuple[Positive, ...] = Field(description="Largest motor torque at the joint, "
                                                            "N m (saturation).")
    encoder_resolution: tuple[Positive, ...] = Field(description="Joint angle per encoder "
                                                                  "count, rad.")
    home: tuple[Real, ...] = Field(description="Posture the device is reset to, rad.")
    substeps: StrictInt = Field(ge=1, le=1000, description="Integration sub-steps per controller "
                                                     "period.")
    command_delay_samples: StrictInt = Field(
        0, ge=0, le=100, description="Controller periods between reading the encoders and the "
                                     "motors receiving the torque computed from them "
                                     "(computation and I/O); 0: within the period they were "
                                     "read in, an ideal zero-order hold.")
    amplifier_bandwidth_hz: Positive | None = Field(
        None, description="Corner frequency of the current amplifiers, Hz: the motor torque "
                          "follows the command through a first-order lag; null: at once.")

    @property
    def amplifier_time_constant_s(self) -> float:
        """Time constant of the amplifiers' lag, ``1 / (2 pi f)``, s (0 for ideal amplifiers)."""
        f = self.amplifier_bandwidth_hz
        return 0.0 if f is None else 1.0 / (2.0 * math.pi * f)

    @model_validator(mode="after")
    def _consistent(self) -> ArmDeviceConfig:
        n = len(self.joints)
        if len(set(self.joints)) != n:
            raise ValueError("joints has duplicate names")
        for name in _PER_JOINT:
            if len(getattr(self, name)) != n:
                raise ValueError(f"{name} has {len(getattr(self, name))} values for {n} joints")
        for joint, coefficients in self.coupled_joints.items():
            if joint in self.joints:
                raise ValueError(f"coupled joint {joint!r} is also a device joint")
            unknown = set(coefficients) - set(self.joints)
            if unknown:
                raise ValueError(f"coupled joint {joint!r} refers to {sorted(unknown)}, which are "
                                 "not device joints")
        return self


def load_arm_config(path: str | Path, **overrides: Any) -> ArmDeviceConfig:
    """Read a sidecar ``NAME.yaml`` into a config; ``model`` defaults to ``NAME``.

    Parameters
    ----------
    path : str or Path
        The sidecar file.
    **overrides
        Fields replacing the sidecar's values (e.g. ``viscous_friction=(0, 0, 0)``).
    """
    path = Path(path)
    # (libyaml's parser where PyYAML has it, as study.protocol.yaml_source.SafeLoader)
    data = yaml.load(path.read_text(encoding="utf-8"),
                     Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    if not isinstance(data, dict):
        raise ValueError(f"{path.name}: a device model is a mapping of parameters")
    data.setdefault("model", path.stem)
    data.update(overrides)
    return ArmDeviceConfig.model_validate(data)

