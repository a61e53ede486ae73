"""The optimal-posture stage of a redundant arm (003, Sect. 4).

Each tick the redundant joint ``r`` is pulled to its target angle by a spring-damper,
``tau_0 = e_r (k (theta* - q_r) - b q_r')``, applied through the dynamically consistent
null-space projector of the handle's positional Jacobian (Khatib 1987),

    tau = (I - J' Jbar') tau_0,   Jbar = M^-1 J' (J M^-1 J')^-1,

so that it accelerates no handle motion: the posture changes under a hand or a wall without a
force at the handle. The target is the redundant joint's home angle (``fixed``, the PHANTOM-like
posture) or the smoothed posture map's angle for a contact on the configuration's sphere in the
handle's direction from its centre (``optimal``; the map is computed when the stage is built, once
per device and sphere, see :mod:`study.devices.redundancy`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from study.control.batching import BatchedStage, as_batch, same_structure
from study.control.contract import StageContext
from study.devices.redundancy import Sphere, posture_map, smooth_map

__all__ = ["OptimalPosture", "MAP_AZIMUTHS", "MAP_ELEVATIONS"]

MAP_AZIMUTHS = np.linspace(-math.pi / 2, math.pi / 2, 32)
"""Azimuths of the posture map's grid, rad (the sphere's half facing the device). An even
number, so that no column lies on azimuth 0: a sphere centred on the arm's plane of symmetry has
its map's ridge there, where the optimum's two ends cost the same and the search's choice
between them would rest on the last bits of floating point."""
MAP_ELEVATIONS = np.linspace(-1.2, 1.2, 17)
"""Elevations of the grid, rad."""


_MAPS: dict[tuple, Any] = {}
"""Smoothed posture maps computed in this process, by device configuration and sphere."""


def _smoothed_map(device: Any, centre: tuple, radius: float, redundant: str,
                  critical: str) -> Any:
    """The smoothed posture map of ``device`` on the sphere, as an interpolator of (elevation,
    azimuth): computed once per process for each device configuration and sphere (every trial
    builds a device of its own; the map depends only on its configuration)."""
    from scipy.interpolate import RegularGridInterpolator

    key = (device.config.model_dump_json(), centre, radius, redundant, critical)
    if key not in _MAPS:
        angles = smooth_map(posture_map(device, Sphere(centre, radius), MAP_AZIMUTHS,
                                        MAP_ELEVATIONS, redundant=redundant, critical=critical))
        if len(_MAPS) >= 8:
            _MAPS.pop(next(iter(_MAPS)))
        _MAPS[key] = RegularGridInterpolator((MAP_ELEVATIONS, MAP_AZIMUTHS), angles,
                                             bounds_error=False, fill_value=None)
    return _MAPS[key]


class OptimalPosture(BatchedStage):
    """The stage of :class:`~study.control.stage_configs.OptimalPostureConfig`.

    Parameters
    ----------
    configs : OptimalPostureConfig or sequence of them
        One per trial (gains may differ; strategy, joints and sphere are shared).
    model : object
        The chain's model workspace (its ``device`` gives the kinematics of the map).
    """

    @classmethod
    def build(cls, configs: Any, context: StageContext) -> OptimalPosture:
        """The stage of a chain (:class:`~study.control.contract.StageSpec`)."""
        return cls(configs, context.model)

    def __init__(self, configs: Any, model: Any) -> None:
        configs, self._single = as_batch(configs)
        same_structure(configs)
        self.config = config = configs[0]
        self._m = model
        device = model.device
        joints = list(device.config.joints)
        for name in (config.redundant_joint, config.critical_joint):
            if name not in joints:
                raise ValueError(f"optimal_posture: {device.config.model} has no joint {name!r} "
                                 f"(joints: {', '.join(joints)})")
        self._r = joints.index(config.redundant_joint)
        self._k = np.array([c.stiffness for c in configs], dtype=float)
        self._b = np.array([c.damping for c in configs], dtype=float)
        self._home = float(device.config.home[self._r])
        self._centre = np.asarray(config.sphere_centre, dtype=float)
        self._map = None
        if config.strategy == "optimal":
            self._map = _smoothed_map(device, tuple(config.sphere_centre),
                                      float(config.sphere_radius), config.redundant_joint,
                                      config.critical_joint)
        self.target = np.full(len(configs), self._home)
        """This tick's target angle of the redundant joint per trial, rad."""

    def reset(self) -> None:
        """No state (the target follows the handle)."""

    def targets(self, x_h: np.ndarray) -> np.ndarray:
        """Target angles for handle positions ``x_h`` (N x 3, m): the map's, or home."""
        if self._map is None:
            return np.full(len(x_h), self._home)
        d = x_h - self._centre
        horizontal = np.hypot(d[:, 0], d[:, 1])
        # the contact point's normal n = d/|d|; Sphere.contact: n = (-cos e cos a, -cos e sin a, sin e)
        elevation = np.arctan2(d[:, 2], horizontal)
        azimuth = np.arctan2(-d[:, 1], -d[:, 0])
        return self._map(np.column_stack([elevation, azimuth]))

    def apply(self, w: Any) -> None:
        """Add the null-space posture torque of this tick to the command (every trial's mass
        matrix from Pinocchio, the projection for all trials at once)."""
        m = self._m
        self.target[:] = self.targets(w.x_h)
        M = np.stack([m.device.mass_matrix(q) for q in w.q])
        J = w.jac
        JT = np.swapaxes(J, 1, 2)
        tau0 = np.zeros((len(w.q), m.n))
        tau0[:, self._r] = self._k * (self.target - w.q[:, self._r]) - self._b * w.qd[:, self._r]
        Minv_JT = np.linalg.solve(M, JT)
        Jbar = Minv_JT @ np.linalg.pinv(J @ Minv_JT)  # pinv: at a singular posture too
        w.tau += tau0 - (JT @ (np.swapaxes(Jbar, 1, 2) @ tau0[:, :, None]))[:, :, 0]
