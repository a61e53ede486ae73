"""The arm's dynamics in regressor form, ``tau_P = Y(q, qd, qdd) psi`` (001 Eq. 6-8), reduced to
its base parameters.

001 writes the PHANTOM's manipulator torque ``tau_P = M qdd + V(q, qd) + B qd + K q + G(q)`` as a
regressor matrix of known functions of the joint state times a vector of constant parameters.
Here the rigid-body part is the joint-torque regressor of the device's URDF (Pinocchio's, or the
same computed by :func:`~study.devices.rigid_tree.joint_torque_regressor`)
(10 inertial parameters per body: mass, first moments, inertia about the joint frame; gravity
included), taken to the device's coordinates through the parallelogram's joint map
(``theta = S q``, so ``tau = S^T Y_pin(S q, S qd, S qdd)``); the rotor armature, the joint damping
``B`` (with the viscous friction: both are ``qd`` terms), the joint stiffness ``K`` and the
spring's rest offset ``-K q_rest`` are columns of their own. Many of these parameters never act
alone (a body's mass on a parallel axis, links moving together): 001 groups them by hand into
18 parameters (its appendix). This module finds the groups numerically, the standard way of
dynamic identification: the regressor stacked over a fixed low-discrepancy set of states is
reduced to its independent columns (taken in order, :func:`_independent_columns`), and the *base
parameters* are ``beta = psi_independent + C psi_dependent``, with ``C`` the least-squares
combination of the independent columns that gives the dependent ones, so that ``Y psi = Y_b
beta`` at every state. ``beta`` is what data can identify, and what the adaptive stage
estimates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from study.devices.rigid_tree import joint_torque_regressor, to_tree, transposed_times
from study.kernels import kernel

__all__ = ["BaseRegressor", "device_regressor"]

_INERTIAL = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
"""Pinocchio's order of a body's dynamic parameters (``Inertia.toDynamicParameters``)."""
_STATES = 256
"""States stacked to find the base parameters (each gives one row per joint)."""
_RANK_TOL = 1e-8
"""Length, relative to the longest column, of a column's part orthogonal to the columns before
it below which it depends on them (the shipped arms have 1e-16 or above 1e-3)."""


@dataclass(frozen=True)
class _Columns:
    independent: np.ndarray
    dependent: np.ndarray
    combination: np.ndarray  # C: W_dependent = W_independent C
    gram: np.ndarray  # W_b^T W_b / rows over the reference states


class BaseRegressor:
    """The base-parameter regressor of an arm (:class:`~study.devices.arm.ArmDevice`).

    Parameters
    ----------
    device : ArmDevice
        The arm: its Pinocchio model (gravity and armature set, any added handle mass), joint
        map and joint names.

    Attributes
    ----------
    names : tuple of str
        Name of each base parameter: the full parameter whose column stands for its group
        (``upper_arm.mx``, ``armature.yaw``, ``damping.shoulder``, ...).
    full_names : tuple of str
        Name of each full parameter (the regressor's columns before reduction).
    """

    def __init__(self, device) -> None:
        self._model = device.model
        self._data = self._model.createData()
        self._s = np.asarray(device.joint_map, dtype=float)
        self.n = n = self._s.shape[1]
        self._rigid = 10 * (self._model.njoints - 1)
        self._joints = np.arange(n)
        self._blank = np.zeros((n, self._rigid + 4 * n))  # the spring offsets' identity set
        self._blank[self._joints, self._rigid + 3 * n + self._joints] = 1.0
        tree = device.rigid_tree
        self.kernel_arguments = None if tree is None else (
            tree.parent, tree.rotation0, tree.translation0, tree.axis, tree.gravity,
            np.ascontiguousarray(self._s))
        """The arm's constants for :func:`device_regressor` (None: a joint the kernels do not
        implement; :meth:`full` then takes Pinocchio's regressor)."""
        self._work = self.kernel_work()
        joints = tuple(device.config.joints)
        bodies = tuple(self._model.names[i] for i in range(1, self._model.njoints))
        links = [self._child_link(i) for i in range(1, self._model.njoints)]
        self.full_names = (*(f"{link or body}.{p}" for body, link in zip(bodies, links)
                             for p in _INERTIAL),
                           *(f"{kind}.{j}" for kind in ("armature", "damping", "stiffness",
                                                        "spring_offset") for j in joints))
        self._columns = self._reduce()
        self.names = tuple(self.full_names[i] for i in self._columns.independent)

    def _child_link(self, joint_id: int) -> str:
        for frame in self._model.frames:
            if frame.parentJoint == joint_id and frame.type == pin.FrameType.BODY:
                return frame.name
        return ""

    @property
    def independent(self) -> np.ndarray:
        """The full regressor's columns that the base parameters stand for (sorted)."""
        return self._columns.independent

    @property
    def size(self) -> int:
        """Number of base parameters."""
        return len(self.names)

    def kernel_work(self) -> np.ndarray:
        """A work space for :func:`device_regressor` on this arm (a caller that runs it per
        tick keeps one)."""
        return np.empty(regressor_work_size(self._s.shape[0]))

    def full(self, q, qd, qdd) -> np.ndarray:
        """The full regressor at one state, joints x full parameters (N m per parameter unit).

        ``full(q, qd, qdd) @ full_parameters(...)`` is the torque the motors must give for the
        arm alone to follow ``qdd``: rigid-body dynamics with gravity and armature, joint
        damping and friction, and the joint springs.
        """
        if self.kernel_arguments is None:
            return self._pinocchio_full(q, qd, qdd)
        out = self._blank.copy()  # [S^T Y_pin, diag(qdd), diag(qd), diag(q), I]
        device_regressor(*self.kernel_arguments, np.asarray(q, dtype=float),
                         np.asarray(qd, dtype=float), np.asarray(qdd, dtype=float), out,
                         self._work)
        return out

    def _pinocchio_full(self, q, qd, qdd) -> np.ndarray:
        """:meth:`full` from Pinocchio's joint-torque regressor."""
        s = self._s
        q, qd, qdd = (np.asarray(v, dtype=float) for v in (q, qd, qdd))
        out = self._blank.copy()
        y_pin = pin.computeJointTorqueRegressor(self._model, self._data, s @ q, s @ qd, s @ qdd)
        out[:, :self._rigid] = s.T @ y_pin
        rows, rigid = self._joints, self._rigid
        n = self.n
        out[rows, rigid + rows] = qdd
        out[rows, rigid + n + rows] = qd
        out[rows, rigid + 2 * n + rows] = q
        return out

    def full_parameters(self, device) -> np.ndarray:
        """The full parameter vector of ``device`` (the truth of a simulated arm)."""
        inertial = np.concatenate([device.model.inertias[i].toDynamicParameters()
                                   for i in range(1, device.model.njoints)])
        c = device.config
        armature = np.asarray(c.armature, float)  # on the motor joints (ArmDevice)
        b = np.asarray(c.viscous_friction, float) + np.asarray(c.damping, float)
        k = np.asarray(c.stiffness, float)
        return np.concatenate([inertial, armature, b, k, -k * np.asarray(c.rest_angle, float)])

    def rigid_body_mask(self) -> np.ndarray:
        """Full parameters of the rigid bodies and the rotors (what a CAD model knows)."""
        n_inertial = 10 * (self._model.njoints - 1)
        mask = np.zeros(len(self.full_names), dtype=bool)
        mask[:n_inertial + self.n] = True
        return mask

    def a_priori(self, device, scale: float = 1.0) -> np.ndarray:
        """The base parameters of an a priori model of ``device``: its rigid bodies and rotors
        times ``scale``, no joint friction, damping or stiffness."""
        full = self.full_parameters(device)
        return self.base_parameters(np.where(self.rigid_body_mask(), full, 0.0) * scale)

    def base_parameters(self, full_parameters: np.ndarray) -> np.ndarray:
        """``beta = psi_independent + C psi_dependent``: the base parameters of a full
        parameter vector."""
        c = self._columns
        p = np.asarray(full_parameters, dtype=float)
        return p[c.independent] + c.combination @ p[c.dependent]

    @property
    def column_rms(self) -> np.ndarray:
        """RMS over the reference states of each base regressor column (N m per unit of its
        parameter): the torque scale of each parameter."""
        return np.sqrt(np.diag(self._columns.gram))

    def torque_error(self, estimate: np.ndarray, truth: np.ndarray) -> float:
        """``RMS(Y_b (estimate - truth)) / RMS(Y_b truth)`` over the reference states: the error
        of an estimate as a fraction of the torque the true parameters produce."""
        g = self._columns.gram
        d = np.asarray(estimate, dtype=float) - truth
        return float(math.sqrt(max(d @ g @ d, 0.0) / (truth @ g @ truth)))

    def base(self, q, qd, qdd) -> np.ndarray:
        """The base regressor ``Y_b`` at one state, joints x base parameters."""
        return self.full(q, qd, qdd)[:, self._columns.independent]

    def reference_rows(self) -> np.ndarray:
        """The full regressor stacked over the reference states, (states x joints) x full
        parameters: angles over +-pi/2 about zero, speeds to 3 rad/s and accelerations to 30
        rad/s^2 at :data:`_STATES` fixed low-discrepancy points, wide enough that only
        structural dependences are left."""
        from scipy.stats import qmc

        n = self.n
        points = qmc.Halton(d=3 * n, scramble=False).random(_STATES + 1)[1:] * 2.0 - 1.0
        scale = np.concatenate([np.full(n, np.pi / 2), np.full(n, 3.0), np.full(n, 30.0)])
        return np.vstack([self.full(*np.split(p * scale, 3)) for p in points])

    def _reduce(self) -> _Columns:
        w = self.reference_rows()
        independent = _independent_columns(w, _RANK_TOL)
        dependent = np.setdiff1d(np.arange(w.shape[1]), independent)
        # express the dependent columns through the independent ones
        a = w[:, independent]
        combination, *_ = np.linalg.lstsq(a, w[:, dependent], rcond=None)
        combination[np.abs(combination) < 1e-12] = 0.0
        return _Columns(independent, dependent, combination, a.T @ a / a.shape[0])


def _independent_columns(w: np.ndarray, tolerance: float) -> np.ndarray:
    """The columns of ``w`` taken in their order, each kept if its part orthogonal to the ones
    kept before is longer than ``tolerance`` times the longest column (Gram-Schmidt, twice).

    A column-pivoted QR would pick the longest remaining column at each step, and where several
    columns of one group are equally long (a body's first moment and its neighbour's along one
    axis), which of them it picks turns on rounding: a perturbation of 1e-14 of the stacked
    regressor changes the PHANTOM's pick. Taken in order, each decision is a distance from the
    span of the columns before it, which is either about 1e-16 or above 1e-3 of the longest
    column for the shipped arms: the first column of each group stands for it, whatever the
    machine.
    """
    scale = float(np.linalg.norm(w, axis=0).max())
    basis = np.zeros((w.shape[0], 0))
    kept = []
    for j in range(w.shape[1]):
        v = w[:, j].copy()
        for _ in range(2):
            v -= basis @ (basis.T @ v)
        norm = float(np.linalg.norm(v))
        if norm > tolerance * scale:
            kept.append(j)
            basis = np.column_stack([basis, v / norm])
    return np.array(kept, dtype=np.intp)


def regressor_work_size(nb: int) -> int:
    """The work space :func:`device_regressor` takes for a tree of ``nb`` bodies (float64
    values)."""
    return 3 * nb + 10 * nb * nb


@kernel
def device_regressor(parent, rotation0, translation0, axis, gravity, s, q, qd, qdd, out, work):
    """:meth:`BaseRegressor.full` at one state into ``out`` (joints x full parameters; its
    spring-offset columns, the identity, already set): ``S^T Y(S q, S qd, S qdd)`` from
    :func:`~study.devices.rigid_tree.joint_torque_regressor`, then the armature, damping and
    stiffness columns ``diag(qdd)``, ``diag(qd)``, ``diag(q)``. ``work``: at least
    :func:`regressor_work_size` values (its contents do not matter), so that the call
    allocates nothing."""
    nb, n = s.shape
    theta, theta_d, theta_dd = work[:nb], work[nb:2 * nb], work[2 * nb:3 * nb]
    to_tree(s, q, theta)
    to_tree(s, qd, theta_d)
    to_tree(s, qdd, theta_dd)
    y = work[3 * nb:3 * nb + 10 * nb * nb].reshape(nb, 10 * nb)
    joint_torque_regressor(parent, rotation0, translation0, axis, gravity, theta, theta_d,
                           theta_dd, y)
    rigid = 10 * nb
    transposed_times(s, y, out[:, :rigid])
    for j in range(n):
        out[j, rigid + j] = qdd[j]
        out[j, rigid + n + j] = qd[j]
        out[j, rigid + 2 * n + j] = q[j]
