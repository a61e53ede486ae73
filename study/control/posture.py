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
from study.devices.rigid_tree import mapped_mass_matrices
from study.kernels import kernel

__all__ = ["OptimalPosture", "MAP_AZIMUTHS", "MAP_ELEVATIONS"]

MAP_AZIMUTHS = np.linspace(-math.pi / 2, math.pi / 2, 32)
"""Azimuths of the posture map's grid, rad (the sphere's half facing the device). An even
number, so that no column lies on azimuth 0: a sphere centred on the arm's plane of symmetry has
its map's ridge there, where the optimum's two ends cost the same and the search's choice
between them would rest on the last bits of floating point."""
MAP_ELEVATIONS = np.linspace(-1.2, 1.2, 17)
"""Elevations of the grid, rad."""


_MAPS: dict[tuple, np.ndarray] = {}
"""Smoothed posture maps computed in this process, by device configuration and sphere."""


def _smoothed_map(device: Any, centre: tuple, radius: float, redundant: str,
                  critical: str) -> np.ndarray:
    """The smoothed posture map of ``device`` on the sphere, rad, ``[elevation, azimuth]`` on
    :data:`MAP_ELEVATIONS` x :data:`MAP_AZIMUTHS`: computed once per process for each device
    configuration and sphere (every trial builds a device of its own; the map depends only on
    its configuration)."""
    key = (device.config.model_dump_json(), centre, radius, redundant, critical)
    if key not in _MAPS:
        angles = smooth_map(posture_map(device, Sphere(centre, radius), MAP_AZIMUTHS,
                                        MAP_ELEVATIONS, redundant=redundant, critical=critical))
        if len(_MAPS) >= 8:
            _MAPS.pop(next(iter(_MAPS)))
        _MAPS[key] = angles
    return _MAPS[key]


@kernel
def _cell(grid, x):
    """The cell of the ascending ``grid`` that holds ``x`` (its first and last cell beyond the
    ends) and ``x``'s fraction of the way across it (below 0 or above 1 there)."""
    n = grid.shape[0]
    i = 0
    while i < n - 2 and x >= grid[i + 1]:
        i += 1
    return i, (x - grid[i]) / (grid[i + 1] - grid[i])


@kernel
def _map_targets(elevations, azimuths, angles, centre, x_h, target):
    """The map's angle (rad) for the contact on the sphere in the direction of each handle
    position ``x_h`` (m, (n, 3)) from ``centre`` into ``target``: bilinear in (elevation,
    azimuth), extrapolated linearly beyond the grid (scipy's ``RegularGridInterpolator``,
    ``method="linear"``, ``fill_value=None``). The contact's normal is ``d / |d|`` with ``d =
    x_h - centre``, :meth:`Sphere.contact`'s ``(-cos e cos a, -cos e sin a, sin e)``."""
    for k in range(x_h.shape[0]):
        d0 = x_h[k, 0] - centre[0]
        d1 = x_h[k, 1] - centre[1]
        d2 = x_h[k, 2] - centre[2]
        elevation = np.arctan2(d2, np.hypot(d0, d1))
        azimuth = np.arctan2(-d1, -d0)
        i, u = _cell(elevations, elevation)
        j, v = _cell(azimuths, azimuth)
        target[k] = ((1.0 - u) * ((1.0 - v) * angles[i, j] + v * angles[i, j + 1])
                     + u * ((1.0 - v) * angles[i + 1, j] + v * angles[i + 1, j + 1]))


@kernel
def _null_space_torques(M, jac, q, qd, r, target, k, b, tau):
    """Add to ``tau`` (N m, (n, dof)) each arm's posture torque ``tau_0 = e_r (k (target - q_r)
    - b q_r')`` projected into the null space of its handle Jacobian ``J`` ((n, 3, dof)) with
    the mass matrix ``M`` ((n, dof, dof)): ``tau_0 - J' Jbar' tau_0``, ``Jbar = M^-1 J'
    (J M^-1 J')^+`` (the pseudo-inverse: at a singular posture too)."""
    for i in range(q.shape[0]):
        J = np.ascontiguousarray(jac[i])
        JT = np.ascontiguousarray(J.T)
        minv_jt = np.linalg.solve(M[i], JT)
        jbar = minv_jt @ np.linalg.pinv(J @ minv_jt)
        tau_r = k[i] * (target[i] - q[i, r]) - b[i] * qd[i, r]
        for a in range(q.shape[1]):
            projected = 0.0
            for c in range(3):
                projected += JT[a, c] * jbar[r, c]
            tau[i, a] -= projected * tau_r
        tau[i, r] += tau_r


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
        if config.strategy == "optimal" and device.rigid_tree is None:
            raise ValueError(f"optimal_posture: {device.config.model} has a joint the posture "
                             "search does not implement (revolute joints about an axis only); "
                             "strategy fixed holds the posture at home on any arm")
        if config.strategy == "optimal":
            self._map = _smoothed_map(device, tuple(config.sphere_centre),
                                      float(config.sphere_radius), config.redundant_joint,
                                      config.critical_joint)
        self.target = np.full(len(configs), self._home)
        """This tick's target angle of the redundant joint per trial, rad."""
        self._s = np.ascontiguousarray(device.joint_map, dtype=float)
        self._mass = np.zeros((len(configs), model.n, model.n))

    def reset(self) -> None:
        """No state (the target follows the handle)."""

    def targets(self, x_h: np.ndarray) -> np.ndarray:
        """Target angles for handle positions ``x_h`` (N x 3, m): the map's, or home."""
        x_h = np.ascontiguousarray(x_h, dtype=float)
        if self._map is None:
            return np.full(len(x_h), self._home)
        out = np.empty(len(x_h))
        _map_targets(MAP_ELEVATIONS, MAP_AZIMUTHS, self._map, self._centre, x_h, out)
        return out

    def apply(self, w: Any) -> None:
        """Add the null-space posture torque of this tick to the command (every trial's mass
        matrix and projection in compiled kernels; on an arm without a
        :attr:`~study.devices.arm.ArmDevice.rigid_tree`, the mass matrices from Pinocchio)."""
        if self._map is not None:
            _map_targets(MAP_ELEVATIONS, MAP_AZIMUTHS, self._map, self._centre, w.x_h,
                         self.target)
        # (the device's model of this tick: a hand mass added since the stage was built counts)
        device = self._m.device
        tree = device.rigid_tree
        if tree is not None:
            mapped_mass_matrices(*tree.arrays, w.q, self._s, self._mass)
        else:  # a joint the kernels do not implement: Pinocchio's mass matrix, trial by trial
            for i, q in enumerate(w.q):
                self._mass[i] = device.mass_matrix(q)
        _null_space_torques(self._mass, w.jac, w.q, w.qd, self._r, self.target, self._k,
                            self._b, w.tau)
