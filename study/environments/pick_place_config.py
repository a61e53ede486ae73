"""Geometry of the pick-and-place scene: the plane of the motion, the world-scene mapping, and
the scene's parameters (see :mod:`study.environments.pick_place` for the physics)."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, StrictInt, model_validator

from study.quantities import Flag, KeyProblem, Fraction, NonNegative, Positive, Real

__all__ = ["PLANE_NORMAL", "SCENE_X_AXIS", "SCENE_Y_AXIS", "TABLE_HALF_LENGTH_M",
           "PickPlaceConfig", "scene_to_world", "world_to_scene", "scene_path"]

SCENE_X_AXIS: tuple[float, float, float] = (0.0, 1.0, 0.0)
"""World unit vector of scene x (horizontal, along the transfer): world +y."""
SCENE_Y_AXIS: tuple[float, float, float] = (0.0, 0.0, 1.0)
"""World unit vector of scene y (up): world +z."""
PLANE_NORMAL: tuple[float, float, float] = (1.0, 0.0, 0.0)
"""World unit vector normal to the scene plane (scene x cross scene y): world +x."""

TABLE_HALF_LENGTH_M = 1.0  # table extent either side of the cylinder


def world_to_scene(vector: Any) -> tuple[float, float]:
    """Scene ``(x, y)`` of a world position or force (its component along the normal dropped).

    Parameters
    ----------
    vector : array_like
        Three world components, m or N.
    """
    world = np.asarray(vector, dtype=float).reshape(3)
    return float(world @ SCENE_X_AXIS), float(world @ SCENE_Y_AXIS)


def scene_to_world(xy: Any, normal: float = 0.0) -> np.ndarray:
    """World vector of scene ``(x, y)``, plus ``normal`` along :data:`PLANE_NORMAL`.

    Parameters
    ----------
    xy : array_like
        Scene components, m or N.
    normal : float
        Component along the plane normal, m or N.
    """
    x, y = (float(c) for c in xy)
    return (x * np.asarray(SCENE_X_AXIS) + y * np.asarray(SCENE_Y_AXIS)
            + normal * np.asarray(PLANE_NORMAL))


class PickPlaceConfig(BaseModel):
    """The pick-and-place scene (SI units, scene coordinates: x along the transfer, y up)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    type: Literal["pick_and_place"] = Field(description="Environment kind.")
    object_mass: Positive = Field(0.47, description="Mass of the object, kg (004, Sect. "
                                                         "3.2).")
    object_width: Positive = Field(0.08, description=(
        "Width of the object along the transfer, m (estimate: 004 gives only the mass; an 8 cm "
        "box of 0.47 kg has the density of a ballasted plastic part, 920 kg/m^3)."))
    object_height: Positive = Field(0.08, description="Height of the object, m (estimate, "
                                                           "as object_width).")
    object_rotates: Flag = Field(False, description=(
        "Whether the object turns in the plane (moment of a uniform box) or keeps its "
        "orientation (infinite moment; 004 couples the object's orientation to the 6-DOF handle "
        "and balanced the object against torques)."))
    cylinder_height: Positive = Field(0.08, description="Height of the cylinder standing on "
                                                             "the table, m (004, Fig. 7 caption).")
    cylinder_diameter: Positive = Field(0.05, description=(
        "Diameter of the cylinder, its width in the plane, m (estimate: 004 calls it small and "
        "gives only its height)."))
    cylinder_position: Real = Field(0.0, description=(
        "Scene x of the cylinder's axis, m (estimate: midway between the targets)."))
    start: Real = Field(-0.15, description=(
        "Scene x of the start target (centre of the object resting on it), m (estimate: 30 cm "
        "transfer inside the 45 cm workspace of the Virtuose 6D35-45 used by 004)."))
    end: Real = Field(0.15, description="Scene x of the end target, m (estimate, as start).")
    table_height: Real = Field(-0.40, description=(
        "Scene y of the table top, m (estimate: the object resting on it has its centre 1 cm "
        "below the Virtuose handle's home height, z = -0.35 m in device_models/)."))
    gravity: NonNegative = Field(9.81, description="Gravitational acceleration (down), m/s^2 "
                                                     "(standard gravity).")
    friction_table: NonNegative = Field(0.4, description=(
        "Coulomb friction coefficient object-table (static = kinetic in pymunk) (estimate: "
        "printed plastic on a laminate table top, 0.3-0.5)."))
    friction_cylinder: NonNegative = Field(0.3, description=(
        "Coulomb friction coefficient object-cylinder (estimate: plastic on plastic)."))
    elasticity: Fraction = Field(0.0, description=(
        "Restitution of the object's contacts (estimate: 0, a hard plastic object set down by "
        "hand does not bounce)."))
    collision_slop: Positive = Field(1e-4, description=(
        "Overlap of shapes left uncorrected, m (pymunk's default 0.1 is for pixel units: 10 cm "
        "here)."))
    iterations: StrictInt = Field(20, ge=1, le=1000, description=(
        "Contact solver iterations per sub-step (pymunk's default is 10; one body on static "
        "shapes converges in fewer, the margin is for two-point contacts of a rotating "
        "object)."))
    substeps: StrictInt = Field(1, ge=1, le=1000, description=(
        "pymunk steps per controller tick (the contacts are rigid, not springs, so 1 kHz needs "
        "no sub-stepping for stability; more sub-steps resolve impacts finer)."))
    target_tolerance: Positive = Field(0.01, description=(
        "Largest horizontal distance of the object's centre from the end target for the object "
        "to count as placed, m (estimate: 004's targets are squares the size of the object's "
        "outline; 1 cm is an eighth of its width)."))
    lift_threshold: Positive = Field(0.005, description=(
        "Height of the object's bottom above the table for it to count as picked up, m "
        "(estimate)."))
    placed_speed: Positive = Field(0.02, description=(
        "Largest object speed for it to count as placed (set down, not sliding through), m/s "
        "(estimate)."))

    @model_validator(mode="after")
    def _targets_clear_of_the_cylinder(self) -> PickPlaceConfig:
        clearance = 0.5 * (self.cylinder_diameter + self.object_width)
        for name in ("start", "end"):
            offset = abs(getattr(self, name) - self.cylinder_position)
            if offset < clearance:
                raise KeyProblem(name, f"{getattr(self, name)} m: an object resting there "
                                       f"overlaps the cylinder (needs {clearance} m from its "
                                       "axis)")
            if offset + 0.5 * self.object_width > TABLE_HALF_LENGTH_M:
                raise KeyProblem(name, f"{getattr(self, name)} m is off the table, which ends "
                                       f"{TABLE_HALF_LENGTH_M} m from the cylinder")
        if (self.start - self.cylinder_position) * (self.end - self.cylinder_position) > 0:
            raise ValueError("start and end lie on the same side of the cylinder: the task "
                             "passes over it")
        return self

    @property
    def cylinder_top(self) -> float:
        """Scene y of the cylinder's top, m."""
        return self.table_height + self.cylinder_height

    @property
    def rest_height(self) -> float:
        """Scene y of the centre of the level object resting on the table, m."""
        return self.table_height + 0.5 * self.object_height


def scene_path(env: PickPlaceConfig, task: Any) -> tuple[tuple[float, float], ...]:
    """Start, via point and end of the object's centre, scene coordinates, m: from the start
    target over the cylinder (``task.via_height`` above its top, ``task`` the pick-and-place
    task's section) to the end target."""
    rest = env.rest_height
    apex = env.cylinder_top + task.via_height + 0.5 * env.object_height
    return (env.start, rest), (env.cylinder_position, apex), (env.end, rest)
