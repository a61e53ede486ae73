"""The per-tick workspace of a controller chain: what its stages share, the device model they
evaluate, and the output of a tick."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from study.devices.rigid_tree import RigidTree
from study.kernels import COMPILED

__all__ = ["ChainOutput", "Tick"]

class ChainOutput:
    """Command and decomposition of one tick; its arrays are overwritten by the next tick.

    Forces are at the handle, world axes, N; joint torques per device joint, N m. Copy what must
    outlive the tick. A chain of one configuration gives one trial's arrays (3 values for a
    force); a batch gives them with a leading trial axis (N x 3), and :attr:`saturated`,
    :attr:`passivity_energy` and :attr:`passivity_alpha` as arrays of N values.

    Attributes
    ----------
    tau : numpy.ndarray
        Joint torque command after saturation: what to pass to the device's ``step``.
    tau_requested : numpy.ndarray
        Joint torque command of the stages and the guide, ``tau_model + J^T (f_port +
        f_guide)``, before saturation.
    handle_position, handle_velocity : numpy.ndarray
        Handle position (m) and velocity ``J qd`` (m/s) from the measured joint state.
    handle_jacobian : numpy.ndarray
        Linear handle Jacobian ``J`` at the measured joint state, world axes, 3 x joints, m/rad.
    force_map : numpy.ndarray
        ``P = (J J^T)^-1 J``, 3 x joints, rad/m: the handle force of a joint torque.
    tau_gravity, tau_damping, tau_inertia : numpy.ndarray
        Joint torques of gravity compensation, viscous-friction compensation and inertia
        (``M qdd_hat + C qd``) compensation, as the stages computed them (before any low-pass).
    force_total : numpy.ndarray
        ``F_HI``: the handle force of the saturated command.
    force_gravity, force_damping, force_inertia : numpy.ndarray
        The handle forces of ``tau_gravity``, ``tau_damping`` and ``tau_inertia`` (004, Table 2:
        damping and inertia compensation).
    force_coupling : numpy.ndarray
        Force of the virtual couplings on the handle (004, Table 2: "force on the virtual
        object", the object's reaction rendered on the handle).
    force_object : numpy.ndarray
        Force of the couplings on the virtual object, for the environment: ``-force_coupling``,
        and ``-(force_coupling + force_passivity)`` when the passivity controller observes the
        coupling (its damping is then inside the coupling).
    force_passivity : numpy.ndarray
        Force added by the passivity controller on the handle, ``-alpha v`` (``v = v_h``, or
        ``v_h - v_o`` on the coupling's port).
    force_port : numpy.ndarray
        Port force delivered: couplings and passivity controller after any low-pass and
        saturation (what the passivity observer books).
    force_guide : numpy.ndarray
        Force of the chain's guide on the handle (zero without one).
    """

    def __init__(self, w: Tick, single: bool) -> None:
        def view(values: np.ndarray) -> np.ndarray:
            return values[0] if single else values

        self._single = single
        self._w = w
        self.tau_gravity, self.tau_damping, self.tau_inertia, self.tau = (
            view(w.tau_parts[:, :, i]) for i in range(4))
        self.force_gravity, self.force_damping, self.force_inertia, self.force_total = (
            view(w.force_parts[:, i]) for i in range(4))
        self.tau_requested = view(w.tau_requested)
        self.handle_position = view(w.x_h)
        self.handle_velocity = view(w.v_h)
        self.handle_jacobian = view(w.jac)
        self.force_map = view(w.p)
        self.force_coupling = view(w.force_coupling)
        self.force_object = view(w.force_object)
        self.force_passivity = view(w.force_passivity)
        self.force_guide = view(w.force_guide)
        self.force_port = view(w.f)

    @property
    def saturated(self) -> Any:
        """Whether saturation changed the command (bool, or N bools)."""
        s = self._w.saturated
        return bool(s[0]) if self._single else s

    @property
    def passivity_energy(self) -> Any:
        """Energy the passivity observer holds after this tick, J (0 without the stage)."""
        e = self._w.passivity_energy
        return float(e[0]) if self._single else e

    @property
    def passivity_alpha(self) -> Any:
        """Damping the passivity controller added this tick, N s/m (largest axis in
        ``per_axis``)."""
        a = self._w.passivity_alpha
        return float(a[0]) if self._single else a


class Tick:
    """What the stages of one tick share: (N, ...) arrays allocated once per chain.

    The stages add into two accumulators, the joint torques ``tau`` of the model terms and the
    port force ``f`` on the handle, and into the decomposition (``tau_parts``: gravity, damping,
    inertia and, at the end, the saturated command; ``force_coupling``, ``force_passivity``).
    """

    def __init__(self, trials: int, n: int, nv: int, identity: bool) -> None:
        self.n = n
        self.q = np.zeros((trials, n))
        self.qd = np.zeros((trials, n))
        # Pinocchio configuration theta = S q (the same arrays for a serial arm).
        self.theta = self.q if identity else np.zeros((trials, nv))
        self.theta_d = self.qd if identity else np.zeros((trials, nv))
        self.jac6 = np.zeros((trials, 6, n))
        """Handle Jacobian, world-aligned axes at the handle, linear rows first, m/rad and
        rad/rad (a serial arm's Pinocchio Jacobians are stored whole: no slicing per trial)."""
        self.jac = self.jac6[:, :3]
        """Linear handle Jacobian, world axes, m/rad."""
        self.p = np.zeros((trials, 3, n))
        self.x_h = np.zeros((trials, 3))
        self.v_h = np.zeros((trials, 3))
        self.x_o = np.zeros((trials, 3))
        self.v_o = np.zeros((trials, 3))
        self.has_object = False
        # the two accumulators side by side, so that a low-pass filters both in one pass
        self.command = np.zeros((trials, n + 3))
        self.tau = self.command[:, :n]
        self.f = self.command[:, n:]
        self.tau_parts = np.zeros((trials, n, 4))
        self.tau_gravity, self.tau_damping, self.tau_inertia = (
            self.tau_parts[:, :, i] for i in range(3))
        self.force_parts = np.zeros((trials, 4, 3))
        """The handle forces of ``tau_parts``, one row of three per part (contiguous)."""
        self.tau_requested = np.zeros((trials, n))
        self.port_parts = np.zeros((trials, 2, 3))
        """The couplings' and the passivity controller's forces side by side (contiguous)."""
        self.force_coupling = self.port_parts[:, 0]
        self.force_passivity = self.port_parts[:, 1]
        self.force_object = np.zeros((trials, 3))
        self.force_guide = np.zeros((trials, 3))
        self.f_sensor = np.zeros((trials, 3))
        """The handle's force sensor: force of the handle on the hand, N, world axes."""
        self.tau_applied = np.zeros((trials, n))
        """Motor torques applied over the last period, N m (what the loop sent the device)."""
        self.has_sensor = False
        self.theta_rows = list(self.theta)
        """Row views of ``theta``, one per trial (for the per-trial Jacobians)."""
        self.saturated = np.zeros(trials, dtype=bool)
        self.scratch = np.zeros((2, 3, 3))  # the command kernel's J J^T and cofactors
        self.passivity_energy = np.zeros(trials)
        self.passivity_alpha = np.zeros(trials)


class _Model:
    """The device's Pinocchio model seen in device coordinates ``q`` (``theta = S q``), with
    pools for batched inverse dynamics (one thread: trials are parallel across processes)."""

    def __init__(self, device: Any, trials: int) -> None:
        self.device = device
        """The arm (:class:`~study.devices.arm.ArmDevice`), for stages that need its
        kinematics beyond the model terms (a posture map)."""
        self.model = device.model
        self.data = self.model.createData()
        # Kinetic terms of Eq. 4 only: a copy of the model without gravity (armature kept).
        kinetic = pin.Model(self.model)
        kinetic.gravity = pin.Motion.Zero()
        # a pool's size is the number of threads it serves, not of trials
        self.pool = pin.ModelPool(self.model, 1)
        self.kinetic_pool = pin.ModelPool(kinetic, 1)
        self.s = np.asarray(device.joint_map, dtype=float)
        self.n = self.s.shape[1]
        self.nv = self.s.shape[0]
        self.identity = self.nv == self.n and np.array_equal(self.s, np.eye(self.n))
        self.zero = np.zeros((trials, self.nv))
        self.out = np.zeros((trials, self.nv))
        frame = device.config.handle_frame
        body = pin.FrameType.BODY
        self.frame = (self.model.getFrameId(frame, body) if self.model.existFrame(frame, body)
                      else self.model.getFrameId(frame))
        self.translation = self.data.oMf[self.frame].translation
        """The handle frame's position in ``data``: a view that Pinocchio's kinematics update."""
        self.tree = (RigidTree.of(self.model, self.frame) if COMPILED and not self.identity
                     else None)
        """A closed chain's or remapped arm's kinematics for the compiled kernels (None: the
        tick takes the handle's Jacobian from Pinocchio)."""

    def rnea(self, pool: pin.ModelPool, theta: np.ndarray, theta_d: np.ndarray,
             theta_dd: np.ndarray) -> np.ndarray:
        """Inverse dynamics of every trial, ``(N, nv)`` (Pinocchio's batches are columns)."""
        pin.rneaInParallel(1, pool, theta.T, theta_d.T, theta_dd.T, self.out.T)
        return self.out


# -- stages ---------------------------------------------------------------------------------

