"""Multi-joint impedance-type haptic arms simulated with Pinocchio.

A device model is a URDF (kinematics and rigid-body inertia) with a YAML sidecar in
``device_models/`` (viscous friction, joint damping and stiffness, rotor armature, torque limits,
encoder resolution, simulation sub-steps, and the sources of every number). The sidecar loads into
:class:`ArmDeviceConfig`; :class:`ArmDevice` builds the Pinocchio model from the URDF and steps the
arm at the controller rate.

Coordinates. The device's joint coordinates ``q`` are the angles of the URDF joints named in
``joints``: the joints the motors turn, so that motor torques, encoders, armature and friction are
all per device joint. A closed chain (the PHANTOM's parallelogram) is written as a tree whose
extra joints are listed in ``coupled_joints`` as fixed linear combinations of device joints, so
the Pinocchio configuration is ``theta = S q`` with a constant matrix ``S``. The arm's dynamics in
``q`` are those of the Lagrangian restricted to that subspace:
``S^T M(theta) S qdd + S^T nle(theta, S qd) = tau``. A serial arm has ``S = I``.

Plant. ``M(q) qdd + c(q, qd) + g(q) = tau_motor + J(q)^T f_hand - B qd - K (q - q_rest)`` with
``B`` the sum of viscous friction and joint damping (Pinocchio ignores URDF ``<dynamics>``, so
these are added here) and the rotor armature ``eta^2 J_m`` in ``M`` (``model.armature``, on the
motor joints). Forward dynamics: the articulated-body algorithm for a serial arm
(``pin.abaInParallel`` over the arms of a batch); for a closed chain, or device joints that are
not Pinocchio's in order, the reduced equation above, solved in compiled kernels for all the arms
of a batch at once (:mod:`study.devices.rigid_tree`: mass matrix, bias torques and handle
Jacobian equal to Pinocchio's to rounding; a joint the kernels do not implement falls back to
``pin.forwardDynamics`` with the loop as the joint-space constraint ``C theta_dd = 0``,
``C S = 0``, or ``pin.aba``, arm by arm).

Integration. The controller holds the motor torque and the hand force constant over a period
(zero-order hold); inside it the plant is smooth, and :meth:`ArmDevice.step` integrates it with
classical fourth-order Runge-Kutta over ``substeps`` equal sub-steps. RK4 rather than
semi-implicit Euler: its error is fourth order in the step ``h`` (halving ``h`` divides it by 16)
where semi-implicit Euler's is first order, and semi-implicit Euler in ``(q, qd)`` is not
symplectic once the inertia depends on ``q``. When the integrator was chosen (a one-off
comparison, not repeated by a test), the shipped models started at joint speeds up to 2 rad/s and
left to fall under gravity for 3 s kept their energy with RK4 at the models' sub-steps to about
1e-8 (PHANTOM, Virtuose) and 6e-7 (7-DOF) of the initial kinetic energy, and with semi-implicit
Euler at 16 sub-steps, four times the model evaluations, only to 1e-2 to 3e-2, as large as what
the joint damping of a light arm dissipates. The tests check conservation to 1e-5 of the largest
kinetic energy and the energy balances (work in = change of kinetic and potential energy +
dissipation) to 1e-6. The ``substeps`` keep
``h`` far inside RK4's stability limit for the fastest passive mode (``max eig(M^-1 B) h`` below
0.02, against a limit of 2.8). The hand force's torque ``J(q)^T f`` is re-evaluated at every
stage, as the plant's equation says: holding it at the sub-step start, as the force itself is
held, would save three Jacobians per sub-step but moved the handle of a friction-study trial by
up to 1e-5 m (4e-5 m once the encoders' quantisation amplified it, over conditions C1 and C8 for
two participants, in a one-off comparison no test repeats), which is not negligible.

Sensing (:meth:`ArmBatch.sample`, :meth:`ArmDevice.sample`): what a controller reads,
encoder-quantised joint angles and a first-order low-pass of their backward difference over the
simulated time since the previous reading.

Actuation: what reaches the joints of the torque a controller commands. Ideal by default (the
command, held over the period). A device model may delay it by whole periods
(``command_delay_samples``: computation and I/O between reading the encoders and writing the
amplifiers' inputs) and pass it through its current amplifiers' first-order lag
(``amplifier_bandwidth_hz``), exactly over each sub-step, which then holds the lagged torque's
mean over it. A batch's period starts at each :meth:`~ArmBatch.sample` (or
:meth:`~ArmBatch.next_period`), an :class:`ArmDevice`'s at each of its steps.

Batches and devices. The integrator and the sensing are implemented once, in :class:`ArmBatch`:
``n`` copies of one device stepped in lockstep, one trial each, on ``(n, joints)`` arrays, one RK4
sub-step per :meth:`ArmBatch.step`. A stage of a serial arm is one ``pin.abaInParallel`` over
all arms, the handle Jacobians arm by arm, and compiled kernels (:mod:`study.kernels`) for the
arithmetic between them, which loop over the arms; a stage of a closed chain is two kernels. Arms can be
paused (an ``active`` mask), and a diverging arm (non-finite state) stops integrating and is
frozen at its last finite state while the others go on. :class:`ArmDevice`
holds the model and its Pinocchio terms for controllers (mass matrix, gravity, Jacobians,
energies) and is one arm of a batch of its own: its :meth:`~ArmDevice.reset`,
:meth:`~ArmDevice.sample` and :meth:`~ArmDevice.step` (its ``substeps`` sub-steps, each one
:meth:`ArmBatch.step`) and its state are that arm's. Once it diverged, :meth:`ArmDevice.step`
returns ``False`` and :attr:`ArmDevice.diverged` is set.
"""

from __future__ import annotations

import math
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from study.devices.arm_batch import ArmBatch
from study.devices.arm_config import ArmDeviceConfig, load_arm_config
from study.devices.models import shipped_models_dir
from study.devices.rigid_tree import RigidTree

__all__ = ["ArmDevice"]


class ArmDevice:
    """A URDF arm driven by joint motors and pushed by the hand, stepped at the controller rate.

    Parameters
    ----------
    config : ArmDeviceConfig
        Device parameters.
    velocity_filter_hz : float or None
        Cut-off of the first-order low-pass applied to the differentiated encoder angles, Hz;
        ``None`` for the raw backward difference.
    model_dir : Path, optional
        Folder of the URDF named by ``config.urdf``; the shipped ``device_models/`` by default.

    Attributes
    ----------
    q, qd : numpy.ndarray
        True joint angles (rad) and velocities (rad/s) in the device's coordinates (copies;
        :meth:`reset` sets the state).
    q_measured, qd_estimated : numpy.ndarray
        What the last :meth:`sample` read: encoder angles (rad) and velocity estimate (rad/s)
        (copies).
    time : float
        Simulated time since the last :meth:`reset`, s.
    diverged : bool
        Set once the state became non-finite; the device then keeps its last finite state and
        no longer integrates.
    model, data : pinocchio.Model, pinocchio.Data
        The Pinocchio model (armature and gravity set) and the workspace of the model terms
        (:meth:`mass_matrix`, :meth:`handle_jacobian`, ...).

    joint_map : numpy.ndarray
        ``S`` with Pinocchio's ``theta = S q`` (``model.nv`` x number of device joints).

    Notes
    -----
    The state, the sensing and the integrator are those of one arm of an :class:`ArmBatch` the
    device builds for itself (given the new model by :meth:`add_handle_mass`, keeping the state).
    """

    def __init__(self, config: ArmDeviceConfig, velocity_filter_hz: float | None,
                 model_dir: str | Path | None = None) -> None:
        self.config = config
        urdf = Path(config.urdf)
        if not urdf.is_absolute():
            urdf = Path(model_dir if model_dir is not None else shipped_models_dir()) / urdf
        if not urdf.is_file():
            raise FileNotFoundError(f"{config.model}: no URDF {urdf.name} in {urdf.parent}")
        model = pin.buildModelFromUrdf(str(urdf))
        if model.nq != model.nv or any(model.joints[i].nv != 1 for i in range(1, model.njoints)):
            raise ValueError(f"{urdf.name}: only revolute (bounded) and prismatic joints are "
                             "supported")
        if not model.existFrame(config.handle_frame):
            raise ValueError(f"{urdf.name} has no frame {config.handle_frame!r}")
        self.model = model
        self.n = n = len(config.joints)

        def index(name: str) -> int:
            if not model.existJointName(name):
                raise ValueError(f"{urdf.name} has no joint {name!r}")
            return model.joints[model.getJointId(name)].idx_v

        dev_idx = np.array([index(name) for name in config.joints], dtype=np.intp)
        s = np.zeros((model.nv, n))
        s[dev_idx, np.arange(n)] = 1.0
        for name, coefficients in config.coupled_joints.items():
            row = index(name)
            for joint, coefficient in coefficients.items():
                s[row, config.joints.index(joint)] = coefficient
        covered = set(dev_idx.tolist()) | {index(name) for name in config.coupled_joints}
        missing = [model.names[i] for i in range(1, model.njoints)
                   if model.joints[i].idx_v not in covered]
        if missing:
            raise ValueError(f"{urdf.name}: joints {missing} are neither in joints nor in "
                             "coupled_joints")
        self.joint_map = s
        self._dev_idx = dev_idx
        # Generalised forces in device coordinates act on the motor joints: S^T E = I.
        self._place = np.zeros((model.nv, n))
        self._place[dev_idx, np.arange(n)] = 1.0
        self._identity = not config.coupled_joints and np.array_equal(dev_idx, np.arange(n))
        coupled_rows = [index(name) for name in config.coupled_joints]
        # Loop constraint C theta = 0 with C S = 0: theta_c - sum(coefficient theta_j) = 0.
        self._constraint = np.zeros((len(coupled_rows), model.nv))
        for k, row in enumerate(coupled_rows):
            self._constraint[k] = -s[row] @ self._place.T
            self._constraint[k, row] += 1.0
        self._constraint_drift = np.zeros(len(coupled_rows))

        armature = np.zeros(model.nv)
        armature[dev_idx] = config.armature
        model.armature = armature
        model.gravity = pin.Motion(np.array(config.gravity, dtype=float), np.zeros(3))
        body = pin.FrameType.BODY
        self._frame = (model.getFrameId(config.handle_frame, body)
                       if model.existFrame(config.handle_frame, body)
                       else model.getFrameId(config.handle_frame))

        self._b = np.asarray(config.viscous_friction, float) + np.asarray(config.damping, float)
        self._neg_b = -self._b
        self._k = np.asarray(config.stiffness, float)
        self._q_rest = np.asarray(config.rest_angle, float)
        self._has_spring = bool(self._k.any())
        self._k_rest = self._k * self._q_rest
        self._limit = np.asarray(config.torque_limit, float)
        self._resolution = np.asarray(config.encoder_resolution, float)
        self._substeps = config.substeps
        if velocity_filter_hz is not None and not velocity_filter_hz > 0:
            raise ValueError("velocity_filter_hz must be positive or None")
        self._filter_rad_s = (2.0 * math.pi * velocity_filter_hz
                              if velocity_filter_hz is not None else None)

        self.data = model.createData()
        # The state, sensing and integrator: one arm of a batch.
        self._batch = ArmBatch(self, 1)

    def add_handle_mass(self, mass: float) -> None:
        """Add a point mass at the handle frame's origin to the simulated arm (e.g. the hand's).

        The arm keeps its state, encoder reading and velocity estimate; batches built from the
        device before the call keep the model they copied.

        Parameters
        ----------
        mass : float
            The point's mass, kg.
        """
        frame = self.model.frames[self._frame]
        point = pin.Inertia(float(mass), frame.placement.translation, np.zeros((3, 3)))
        self.model.inertias[frame.parentJoint] = self.model.inertias[frame.parentJoint] + point
        self.data = self.model.createData()
        self._batch._bind_model(self.model.copy())
        self.__dict__.pop("rigid_tree", None)  # (the inertias changed)

    # -- state and sensing -------------------------------------------------------------------

    @property
    def q(self) -> np.ndarray:
        """True joint angles, rad (a copy)."""
        return self._batch.q[0]

    @property
    def qd(self) -> np.ndarray:
        """True joint velocities, rad/s (a copy)."""
        return self._batch.qd[0]

    @property
    def q_measured(self) -> np.ndarray:
        """Encoder angles read by the last :meth:`sample`, rad (a copy)."""
        return self._batch.q_measured[0]

    @property
    def qd_estimated(self) -> np.ndarray:
        """Velocity estimate of the last :meth:`sample`, rad/s (a copy)."""
        return self._batch.qd_estimated[0]

    @property
    def time(self) -> float:
        """Simulated time since the last :meth:`reset`, s; it stops once the arm diverged."""
        return float(self._batch.time[0])

    @property
    def diverged(self) -> bool:
        """Whether the state became non-finite; the arm then keeps its last finite state and no
        longer integrates until :meth:`reset`."""
        return bool(self._batch.diverged[0])

    def reset(self, q: Any = None, qd: Any = None) -> None:
        """Put the arm at ``q`` (default: the config's home posture) with velocity ``qd`` (rest);
        time, encoder reading and velocity estimate start again (:meth:`ArmBatch.reset`)."""
        q = np.array(self.config.home if q is None else q, dtype=float).reshape(self.n)
        if qd is not None:
            qd = np.array(qd, dtype=float).reshape(self.n)
        self._batch.reset(q, qd)

    def quantise(self, q: Any) -> np.ndarray:
        """Joint angles as the encoders report them, rad."""
        return self._batch._quantise(np.asarray(q, dtype=float))

    def sample(self) -> tuple[np.ndarray, np.ndarray]:
        """Read the encoders and update the velocity estimate, as the controller does each tick
        (:meth:`ArmBatch.sample`).

        The backward difference is taken over the simulated time since the previous sample.

        Returns
        -------
        q_measured : numpy.ndarray
            Quantised joint angles, rad.
        qd_estimated : numpy.ndarray
            Low-pass filtered backward-difference velocity, rad/s.
        """
        q_measured, qd_estimated = self._batch.sample()
        return q_measured[0].copy(), qd_estimated[0].copy()

    def saturate(self, tau: Any) -> np.ndarray:
        """Motor torques the amplifiers can deliver, N m (clipped joint by joint)."""
        return np.clip(np.asarray(tau, dtype=float), -self._limit, self._limit)

    # -- simulation --------------------------------------------------------------------------

    def step(self, tau_motor: Any, f_hand_world: Any, period: float) -> bool:
        """Advance the arm by one controller period with the inputs held (zero-order hold):
        ``substeps`` RK4 sub-steps of ``period / substeps``, each one :meth:`ArmBatch.step`.

        Parameters
        ----------
        tau_motor : array_like
            Motor torques after saturation, N m, per device joint.
        f_hand_world : array_like or None
            Force the hand applies at the handle frame's origin, N, in the world frame;
            ``None`` for a free handle.
        period : float
            Controller period, s.

        Returns
        -------
        bool
            ``True`` while the state is finite; ``False`` once the simulation diverged (in this
            or an earlier step; the arm then keeps the state of its last finite sub-step, see
            :attr:`diverged`).
        """
        tau = self._checked_torque(tau_motor, period)
        if self.diverged:
            return False
        force = None
        if f_hand_world is not None:
            force = np.asarray(f_hand_world, dtype=float)
            if force.shape != (3,):
                raise ValueError(f"f_hand_world has shape {force.shape}, expected (3,)")
            if not force.any():
                force = None
        h = period / self._substeps
        step = self._batch.step
        self._batch.next_period()  # one step is one period: its command is the period's
        for _ in range(self._substeps):
            if not step(tau, force, h)[0]:
                return False
        return True

    def _checked_torque(self, tau_motor: Any, period: float) -> np.ndarray:
        """The motor torques of a step as an array, after the checks of its inputs."""
        if not period > 0.0:
            raise ValueError("period must be positive")
        tau = np.asarray(tau_motor, dtype=float)
        if tau.shape != (self.n,):
            raise ValueError(f"tau_motor has shape {tau.shape}, expected ({self.n},)")
        return tau

    def step_in_grip(self, tau_motor: Any, anchor: Any, stiffness: float, damping: float,
                     period: float, grips: int) -> bool:
        """Advance the arm by one controller period with the motor torques held and the handle
        held by a grip, a spring (N/m) and damper (N s/m) to ``anchor`` (m, world frame): in
        ``grips`` equal parts, each of ``substeps`` RK4 sub-steps, the grip's force taken again
        for each part at its midpoint (:meth:`ArmBatch.step_in_grip`).

        Returns
        -------
        bool
            ``True`` while the state is finite (as :meth:`step`).
        """
        tau = self._checked_torque(tau_motor, period)
        if isinstance(grips, bool) or not isinstance(grips, int) or grips < 1:
            raise ValueError(f"grips must be a positive integer, found {grips!r}")
        if self.diverged:
            return False
        self._batch.next_period()
        return bool(self._batch.step_in_grip(tau, anchor, stiffness, damping, period / grips,
                                             grips, self._substeps)[0])

    def forward_dynamics(self, q: Any, qd: Any, tau_motor: Any,
                         f_hand_world: Any = None) -> np.ndarray:
        """Joint accelerations of the plant (rad/s^2): motor torques, hand force, friction,
        damping and springs, as integrated by :meth:`step` (:meth:`ArmBatch.forward_dynamics`;
        the state does not change)."""
        return self._batch.forward_dynamics(q, qd, tau_motor, f_hand_world)[0]

    # -- model terms for controllers ---------------------------------------------------------

    def _theta(self, q: Any) -> np.ndarray:
        q = np.asarray(self.q if q is None else q, dtype=float)
        return q if self._identity else self.joint_map @ q

    def mass_matrix(self, q: Any) -> np.ndarray:
        """Joint-space inertia ``M(q)`` in device coordinates, armature included, kg m^2."""
        s = self.joint_map
        m = pin.crba(self.model, self.data, self._theta(q))
        return np.array(m) if self._identity else s.T @ m @ s

    def gravity(self, q: Any) -> np.ndarray:
        """Gravity torques ``g(q)`` (the torques that hold the arm still), N m."""
        g = pin.computeGeneralizedGravity(self.model, self.data, self._theta(q))
        return np.array(g) if self._identity else self.joint_map.T @ g

    def nonlinear(self, q: Any, qd: Any) -> np.ndarray:
        """Coriolis, centrifugal and gravity torques ``c(q, qd) + g(q)``, N m (no friction)."""
        qd = np.asarray(qd, dtype=float)
        theta = self._theta(q)
        if self._identity:
            return np.array(pin.nonLinearEffects(self.model, self.data, theta, qd))
        return self.joint_map.T @ pin.nonLinearEffects(self.model, self.data, theta,
                                                       self.joint_map @ qd)

    def inverse_dynamics(self, q: Any, qd: Any, qdd: Any) -> np.ndarray:
        """Rigid-body torques ``M(q) qdd + c(q, qd) + g(q)`` (``pin.rnea``), N m."""
        s = self.joint_map
        theta = self._theta(q)
        qd = np.asarray(qd, dtype=float)
        qdd = np.asarray(qdd, dtype=float)
        if self._identity:
            return np.array(pin.rnea(self.model, self.data, theta, qd, qdd))
        return s.T @ pin.rnea(self.model, self.data, theta, s @ qd, s @ qdd)

    def passive_torque(self, q: Any, qd: Any) -> np.ndarray:
        """Friction, damping and spring torques acting on the joints, N m."""
        tau = self._neg_b * np.asarray(qd, dtype=float)
        if self._has_spring:
            tau -= self._k * (np.asarray(q, dtype=float) - self._q_rest)
        return tau

    def handle_motion(self) -> tuple[np.ndarray, np.ndarray]:
        """The handle's true position (m) and velocity (m/s), world axes, as new arrays
        (:meth:`ArmBatch.handle_motion`: one kernel call on a closed chain)."""
        position, velocity = self._batch.handle_motion()
        return position[0].copy(), velocity[0].copy()

    def handle_position(self, q: Any = None) -> np.ndarray:
        """Position of the handle frame in the world, m (at ``q``; the true state by default)."""
        pin.framesForwardKinematics(self.model, self.data, self._theta(q))
        return self.data.oMf[self._frame].translation.copy()

    def handle_jacobian(self, q: Any = None) -> np.ndarray:
        """Linear velocity Jacobian of the handle, world axes, 3 x joints, m/rad."""
        jac = pin.computeFrameJacobian(self.model, self.data, self._theta(q), self._frame,
                                       pin.LOCAL_WORLD_ALIGNED)[:3]
        return np.array(jac) if self._identity else jac @ self.joint_map

    @cached_property
    def rigid_tree(self) -> RigidTree | None:
        """The model's constants for the compiled rigid-body kernels
        (:class:`~study.devices.rigid_tree.RigidTree`: the posture search's, the posture
        stage's and the dynamics regressor's), or None where a joint is one they do not
        implement."""
        return RigidTree.of(self.model, self._frame)

    def kinetic_energy(self, q: Any = None, qd: Any = None) -> float:
        """Kinetic energy of links and rotors, J (at the true state by default)."""
        qd = np.asarray(self.qd if qd is None else qd, dtype=float)
        return float(pin.computeKineticEnergy(self.model, self.data, self._theta(q),
                                              qd if self._identity else self.joint_map @ qd))

    def potential_energy(self, q: Any = None) -> float:
        """Gravity and joint-spring potential energy, J (at the true state by default)."""
        q = np.asarray(self.q if q is None else q, dtype=float)
        spring = 0.5 * float(self._k @ (q - self._q_rest) ** 2)
        return float(pin.computePotentialEnergy(self.model, self.data, self._theta(q))) + spring

    @classmethod
    def from_file(cls, path: str | Path, velocity_filter_hz: float | None,
                  **overrides: Any) -> ArmDevice:
        """Build the device of sidecar ``path`` (its URDF beside it), with field overrides."""
        path = Path(path)
        return cls(load_arm_config(path, **overrides), velocity_filter_hz, model_dir=path.parent)

