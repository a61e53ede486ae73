"""The optimal posture of a redundant arm (``003_477622b73940a82c.txt``, Sect. 4).

A 7-DOF arm reaches a handle position with a one-parameter family of postures, set by its
redundant joint (003: the third, turning the forearm about the upper arm). Rendering a stiff
contact loads the joints with ``tau = J' F``; the critical joint (the one with least damping,
hence the lowest stiffness limit ``2 b / T``: the elbow) limits the wall. 003 picks, for each
contact point of its virtual sphere, the redundant angle that minimises the critical joint's
torque for the contact force (its Eq. 12), by golden-section search (MATLAB's ``fminbnd``), stores
the angles as a map over the sphere, smooths the ridge where the optimum jumps from one end of
the joint's range to the other, and drives the redundant joint to the mapped angle.

Here: :class:`SelfMotion` follows the postures that hold the handle at a position as the
redundant joint turns from home (the home posture's branch; the positioning joints solved by damped
least squares in a compiled kernel, the wrist held), :func:`posture_at` is one of them,
:func:`golden_section`
is a bounded golden-section search, :func:`optimal_redundant_angle` minimises
``|(J' n)_critical|`` over the redundant joint's range, :func:`posture_map` does it over a grid of
the sphere, :func:`smooth_map` smooths it, and :func:`posture_axis` linearises the arm at a
posture along the contact normal for a Z-width (:class:`study.stability.zwidth.ArmAxis`).

Estimates where 003 is silent: the redundant joint's range (``+-pi/2``, the "full left" and
"full right" postures), the search tolerance (1e-4 rad, ``fminbnd``'s default), the smoothing (a
Gaussian over the map, periodic in azimuth, of 2 grid cells) and the sphere's place in the URDF's
frame (003's centre (100, -100, -150) mm is in a frame the paper does not define; the sphere here
lies in front of the home posture, see :data:`SPHERE`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from study.errors import StudyError
from study.devices.axes import actuators
from study.stability.zwidth import ArmAxis, simulate_zwidth

__all__ = ["Sphere", "SPHERE", "REGIONS", "SelfMotion", "compare_postures", "golden_section",
           "posture_at", "critical_lever",
           "optimal_redundant_angle", "posture_map", "smooth_map", "posture_axis",
           "REDUNDANT_RANGE"]

REDUNDANT_RANGE = (-math.pi / 2, math.pi / 2)
"""Range of the redundant joint searched, rad (estimate: 003 gives no limits; its extremes are
the "full left" and "full right" postures)."""

_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


@dataclass(frozen=True)
class Sphere:
    """A virtual sphere touched from outside: centre (URDF world frame, m) and radius (m)."""

    centre: tuple[float, float, float]
    radius: float

    def contact(self, azimuth: float, elevation: float) -> tuple[np.ndarray, np.ndarray]:
        """The surface point and its outward normal at ``azimuth`` and ``elevation`` (rad):
        ``(0, 0)`` is the point nearest the device's base (normal -x), positive azimuth turns
        the normal towards -y, positive elevation towards +z."""
        n = np.array([-math.cos(elevation) * math.cos(azimuth),
                      -math.cos(elevation) * math.sin(azimuth), math.sin(elevation)])
        return np.asarray(self.centre) + self.radius * n, n


SPHERE = Sphere(centre=(0.265, 0.0, -0.170), radius=0.050)
"""003's 50 mm sphere, placed 50 mm in front of the home handle position (0.215, 0, -0.170) m
of ``redundant_7dof``, so that the home posture touches its near side (estimate: 003's frame is
not the URDF's)."""


REGIONS: dict[str, tuple[float, float]] = {"a": (-0.4, 0.0), "b": (0.4, 0.0), "c": (0.0, 0.9)}
"""Contact points (azimuth, elevation, rad) of 003's three test regions on :data:`SPHERE`,
placed by the posture map as 003 placed them: (a) and (b) either side of the map's ridge, where
the optimum is the "full right" and "full left" end of the redundant joint's range; (c) high on
the sphere, where the optimum is the home angle (estimate: 003 gives no coordinates)."""


def golden_section(f: Callable[[float], float], lo: float, hi: float,
                   tol: float = 1e-4) -> float:
    """The minimiser of ``f`` on ``[lo, hi]`` by golden-section search, to ``tol`` (the
    bracketing interval's width); the better end is returned if it beats the interior."""
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi and tol > 0):
        raise StudyError(f"golden-section search needs lo < hi and tol > 0, found {lo}, {hi}, {tol}")
    a, b = lo, hi
    c, d = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
    fc, fd = f(c), f(d)
    while b - a > tol:
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - _GOLDEN * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + _GOLDEN * (b - a)
            fd = f(d)
    best = 0.5 * (a + b)
    return min((best, lo, hi), key=f)


_CONVERGED_M = 1e-10
"""A solve ends once the handle is this close to where it was asked, m."""
_REACHED_M = 1e-6
"""Farther than this after a solve's iterations, the position is out of reach, m."""
_MOVE_STEP_M = 0.01
"""The handle's steps along the line from its home position to a posture's position, m."""
_TURN_STEP_RAD = 0.05
"""The redundant joint's steps from its home angle to a posture's angle, rad."""
_ITERATIONS = 50
"""Damped-least-squares iterations per step at most."""


class SelfMotion:
    """The postures of the home posture's branch that hold the handle at ``position`` (m),
    by the angle of joint ``redundant``: the arm's self-motion there.

    The handle is moved from its home position to ``position`` along a straight line in steps of
    :data:`_MOVE_STEP_M`, the redundant joint held at its home angle; then the redundant joint
    turns towards the asked angle in steps of :data:`_TURN_STEP_RAD` while the handle stays.
    Each step is solved by damped least squares on the positional Jacobian to
    :data:`_CONVERGED_M` (:func:`~study.devices.rigid_tree.solve_frame_position`), from the
    step before, so the posture follows the branch continuously, as a posture controller turning
    the joint would move the arm. (Solved from home in one go, the iteration can pass near a
    singular posture, where it takes wild steps and lands on another branch, elbow up or down,
    depending on the last bits of floating point.) The postures at the steps are kept, so a
    search over the angle solves each once.

    Raises
    ------
    StudyError
        If a joint is not a revolute joint the kinematic kernels implement.
    """

    def __init__(self, device, position, redundant: str) -> None:
        from study.devices.rigid_tree import follow_frame_path

        config = device.config
        tree = device.rigid_tree
        if tree is None:
            raise StudyError(f"{config.model}: the posture search needs an arm of revolute "
                             "joints about their frames' axes")
        self._args = (*tree.kinematics, np.ascontiguousarray(device.joint_map, dtype=float))
        self.model = config.model
        self.redundant = config.joints.index(redundant)
        self.position = np.asarray(position, dtype=float)
        q = np.array(config.home, dtype=float)
        start = device.handle_position(q)
        steps = max(1, math.ceil(float(np.linalg.norm(self.position - start)) / _MOVE_STEP_M))
        waypoints = start + np.outer(np.arange(1, steps + 1) / steps, self.position - start)
        reached = follow_frame_path(*self._args, q, waypoints, self.redundant, _ITERATIONS,
                                    _CONVERGED_M, _REACHED_M) == steps
        self.home_angle = float(q[self.redundant])
        self._postures = {1: [q], -1: [q]}  # each way: the postures at the steps, 0 first
        self._ends = {1: 0 if not reached else None, -1: 0 if not reached else None}

    def posture(self, angle: float) -> tuple[np.ndarray, np.ndarray] | None:
        """The posture with the redundant joint at ``angle`` (rad) and the handle's Jacobian
        there (3 x joints, m/rad), or None if the branch does not reach that angle."""
        from study.devices.rigid_tree import solve_frame_position

        way = 1 if angle >= self.home_angle else -1
        k = max(0, math.ceil(abs(angle - self.home_angle) / _TURN_STEP_RAD) - 1)
        if not self._turn_to(way, k):
            return None
        q = self._postures[way][k].copy()
        q[self.redundant] = angle
        jacobian = np.empty((3, len(q)))
        distance = solve_frame_position(*self._args, self.position, self.redundant, q,
                                        _ITERATIONS, _CONVERGED_M, jacobian)
        return (q, jacobian) if distance <= _REACHED_M else None

    def _turn_to(self, way: int, k: int) -> bool:
        """Whether the branch reaches step ``k`` of direction ``way``, solving the steps up to
        it that are not yet."""
        known, end = self._postures[way], self._ends[way]
        if end is not None:
            return k < end
        if k < len(known):
            return True
        angles = self.home_angle + way * _TURN_STEP_RAD * np.arange(len(known), k + 1)
        postures = np.empty((len(angles), len(known[0])))
        q = known[-1].copy()
        from study.devices.rigid_tree import turn_holding_frame

        done = turn_holding_frame(*self._args, q, self.position, self.redundant, angles,
                                  _ITERATIONS, _CONVERGED_M, _REACHED_M, postures)
        known.extend(postures[:done])
        if done < len(angles):
            self._ends[way] = len(known)
        return done == len(angles)


def posture_at(device, position, redundant: str, angle: float) -> np.ndarray:
    """Joint angles of the home posture's branch putting the handle at ``position`` (m) with
    joint ``redundant`` at ``angle`` (rad) (:class:`SelfMotion`).

    Raises
    ------
    StudyError
        If the branch does not reach the position with that redundant angle.
    """
    found = SelfMotion(device, position, redundant).posture(angle)
    if found is None:
        raise StudyError(f"{device.config.model}: {np.round(np.asarray(position, float), 4).tolist()}"
                         f" m is out of reach with {redundant} at {angle:.3f} rad")
    return found[0]


def critical_lever(device, q, normal, critical: str) -> float:
    """``|(J' n)_critical|``: the critical joint's torque per newton of contact force along the
    unit ``normal`` at posture ``q`` (003's Eq. 12 with the force's magnitude divided out), m."""
    J = device.handle_jacobian(q)
    return abs(float(J[:, device.config.joints.index(critical)] @ np.asarray(normal, float)))


def optimal_redundant_angle(device, position, normal, redundant: str = "joint3",
                            critical: str = "joint4", bounds=REDUNDANT_RANGE,
                            tol: float = 1e-4) -> tuple[float, np.ndarray]:
    """The redundant angle in ``bounds`` minimising the critical joint's torque for a contact
    force along ``normal`` at ``position`` (golden-section search), and its posture."""
    motion = SelfMotion(device, position, redundant)
    c = device.config.joints.index(critical)
    normal = np.asarray(normal, dtype=float)

    def cost(angle: float) -> float:  # critical_lever at the posture, inf beyond the branch
        found = motion.posture(angle)
        return math.inf if found is None else abs(float(found[1][:, c] @ normal))
    angle = golden_section(cost, *bounds, tol=tol)
    found = motion.posture(angle)
    if found is None:
        raise StudyError(f"{device.config.model}: no posture reaches "
                         f"{np.round(np.asarray(position, float), 4).tolist()} m")
    return angle, found[0]


def posture_map(device, sphere: Sphere, azimuths, elevations, **kwargs) -> np.ndarray:
    """Optimal redundant angles over the sphere, ``[elevation, azimuth]``, rad."""
    out = np.empty((len(elevations), len(azimuths)))
    for i, el in enumerate(elevations):
        for j, az in enumerate(azimuths):
            p, n = sphere.contact(az, el)
            out[i, j] = optimal_redundant_angle(device, p, n, **kwargs)[0]
    return out


def smooth_map(angles: np.ndarray, sigma: float = 2.0) -> np.ndarray:
    """The map smoothed by a Gaussian of ``sigma`` grid cells (estimate: 003 smooths the ridge
    without saying how), edges held."""
    from scipy.ndimage import gaussian_filter

    return gaussian_filter(np.asarray(angles, dtype=float), sigma=sigma, mode="nearest")


def posture_axis(device, q, normal, redundant: str = "joint3", period_s: float = 1e-3
                 ) -> ArmAxis:
    """The arm at posture ``q`` linearised along the contact ``normal``: the joints that move
    the handle, the redundant one excepted (its posture loop holds it), free; the rest held."""
    config = device.config
    J = device.handle_jacobian(q)
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    r = config.joints.index(redundant)
    free = [i for i in range(len(q)) if i != r and np.linalg.norm(J[:, i]) > 1e-9]
    M = device.mass_matrix(q)[np.ix_(free, free)]
    damping = (np.asarray(config.damping) + np.asarray(config.viscous_friction))[free]
    stiffness = np.asarray(config.stiffness)[free]
    lever = n @ J[:, free]
    resolution = float(np.max(np.abs(lever) * np.asarray(config.encoder_resolution)[free]))
    moving = np.abs(lever) > 1e-12
    force = float(np.min(np.asarray(config.torque_limit)[free][moving] / np.abs(lever[moving])))
    return ArmAxis(f"{config.model} at q = {np.round(q, 3).tolist()} along "
                   f"{np.round(n, 3).tolist()}", M, np.diag(damping), np.diag(stiffness), lever,
                   resolution, force, **actuators(config))


def compare_postures(device, K, B, sphere: Sphere = SPHERE, regions=None, period_s: float = 1e-3,
                     redundant: str = "joint3", critical: str = "joint4") -> list[dict]:
    """Z-width with the optimal and the fixed (PHANTOM-like: redundant joint at home) posture at
    each region's contact point: rows ``{region, posture, angle, B, K_max, K_marginal,
    boundary}`` (the simulated limit on the grid ``K``, the stiffnesses judged marginal and the
    exact limit of the linear loop, N/m)."""

    rows = []
    home = float(device.config.home[device.config.joints.index(redundant)])
    for region, (az, el) in (regions or REGIONS).items():
        p, n = sphere.contact(az, el)
        angle, optimal = optimal_redundant_angle(device, p, n, redundant, critical)
        for posture, q, a in (("optimal", optimal, angle),
                              ("fixed", posture_at(device, p, redundant, home), home)):
            z = simulate_zwidth(posture_axis(device, q, n, redundant, period_s), period_s, K, B)
            rows += [{"region": region, "posture": posture, "angle": a, "B": float(b),
                      "K_max": float(k), "K_marginal": marginal, "boundary": float(e)}
                     for b, k, marginal, e in zip(z.B, z.K_max, z.K_marginal, z.boundary)]
    return rows
