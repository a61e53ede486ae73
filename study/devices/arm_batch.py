"""``n`` copies of one arm stepped in lockstep: the arms' RK4 integrator and sensing.

The plant, the integrator and the sensing are described in :mod:`study.devices.arm`; an
:class:`~study.devices.arm.ArmDevice` is one arm of a batch of its own.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np
import pinocchio as pin

from study.devices.rigid_tree import (RigidTree, dynamics_work_size, mapped_dynamics,
                                     mapped_handle_motion)
from study.kernels import COMPILED, kernel

__all__ = ["ArmBatch"]

def _rk4_tableau(h: float) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """Coefficients of classical RK4 with sub-step ``h`` (s) on the rows ``(q, qd, a1, a2, a3,
    a4)``: the three later stages' ``(q_s, qd_s)`` as products with the first 3, 4 and 5 rows,
    and the update ``(q, qd)`` as a product with all six.

    With the stage velocities ``qd_2 = qd + h/2 a1``, ``qd_3 = qd + h/2 a2``,
    ``qd_4 = qd + h a3``, the stage positions ``q + h/2 qd``, ``q + h/2 qd_2``,
    ``q + h qd_3`` and the update ``q + h/6 (qd + 2 qd_2 + 2 qd_3 + qd_4)``,
    ``qd + h/6 (a1 + 2 a2 + 2 a3 + a4)`` are written out in the rows.
    """
    hh = 0.5 * h
    h6 = h / 6.0
    stages = (np.array([[1.0, hh, 0.0], [0.0, 1.0, hh]]),
              np.array([[1.0, hh, hh * hh, 0.0], [0.0, 1.0, 0.0, hh]]),
              np.array([[1.0, h, 0.0, h * hh, 0.0], [0.0, 1.0, 0.0, 0.0, h]]))
    final = np.array([[1.0, h, h6 * h, h6 * h, h6 * h, 0.0],
                      [0.0, 1.0, h6, 2.0 * h6, 2.0 * h6, h6]])
    return stages, final



class ArmBatch:
    """``n`` copies of one arm stepped in lockstep, one trial each, to share the Python overhead
    of a step across the trials: the arms' integrator and sensing (an :class:`ArmDevice` is one
    arm of a batch).

    Each arm has its own state and follows the plant of the module docstring: one classical RK4
    sub-step per :meth:`step` with the inputs held, the hand force's torque ``J(q)^T f``
    re-evaluated at every stage, and the sensing of :meth:`sample`. A serial arm's stage is one
    ``pin.abaInParallel`` over all arms and two kernels: the stage state as the product of the
    RK4 coefficients with the rows ``(q, qd, a1, a2, a3, a4)`` known so far (the nested stage
    expressions written out, :func:`_rk4_tableau`, which reorders floating-point arithmetic
    only), and the joint torques ``[f, 0, q_s, qd_s, 1] [J; -K; -B; tau + K q_rest]`` per arm.
    Only the handle Jacobians, which Pinocchio does not batch, are taken arm by arm. A closed chain
    (``coupled_joints``) or remapped arm is stepped in device coordinates by two kernels per
    stage, the joint torques and :func:`~study.devices.rigid_tree.mapped_dynamics` (every arm's
    mass matrix, bias torques, hand Jacobian and reduced dynamics in Pinocchio's coordinates
    ``theta = S q``); with a joint those kernels do not implement, or with numba's JIT off
    (:data:`study.kernels.COMPILED`), arm by arm with Pinocchio's
    constrained forward dynamics (``pin.forwardDynamics``) on a closed chain and ``pin.aba``
    otherwise.

    Parameters
    ----------
    device : ArmDevice
        The arm to copy, as it is now: its Pinocchio model (armature, gravity and any mass added
        with :meth:`ArmDevice.add_handle_mass`; later changes to the device do not reach the
        batch), viscous friction, damping, springs, encoders, velocity filter, actuators (command
        delay and amplifier lag, :meth:`_actuated`) and handle frame.
        Its ``substeps`` are not used: the caller passes the sub-step to :meth:`step`.
    n : int
        Number of arms.

    Attributes
    ----------
    n : int
        Number of arms.
    dof : int
        Device joints per arm (the length of ``device.config.joints``).
    config : ArmDeviceConfig
        The device's parameters.
    model, data : pinocchio.Model, pinocchio.Data
        The batch's copy of the device's model and the workspace of its handle Jacobians (and,
        on a closed chain, of its dynamics).

    Notes
    -----
    Arrays are indexed ``[arm, joint]`` (``[arm, axis]`` for handle quantities). :attr:`q`,
    :attr:`qd`, :attr:`q_measured`, :attr:`qd_estimated`, :attr:`time` and :attr:`diverged` are
    copies. :meth:`sample`, :meth:`handle_motion` and :meth:`step` return read-only views of the
    batch's own buffers, which the next call of the same method (and :meth:`reset`) overwrites:
    copy them to keep them.

    ``pin.abaInParallel`` evaluates ABA in Pinocchio's WORLD convention, ``pin.aba`` in the LOCAL
    one (as Pinocchio's other algorithms, e.g. the RNEA of :meth:`ArmDevice.inverse_dynamics`);
    the accelerations differ by rounding (3e-15 relative on the Virtuose, 8e-14 on the 7-DOF arm
    in a one-off comparison, which no test repeats).
    """

    _THREADS = 1
    """Threads of ``pin.abaInParallel``; its model pool needs one data per thread, not per arm."""

    def __init__(self, device: Any, n: int) -> None:  # an ArmDevice (it imports this module)
        n = int(n)
        if n < 1:
            raise ValueError("n must be at least 1")
        self.n = n
        self.dof = dof = device.n
        self.config = device.config
        self._frame = device._frame
        self._identity = device._identity
        self._joint_map = device.joint_map
        self._place = device._place
        self._dev_idx = device._dev_idx
        self._constraint = device._constraint
        self._constraint_drift = device._constraint_drift
        self._k_rest = device._k_rest.copy()
        self._has_spring = device._has_spring
        self._home = np.array(device.config.home, dtype=float)
        self._resolution = device._resolution.copy()
        self._filter_rad_s = device._filter_rad_s

        # Rows q, qd (the state) and the four stage accelerations, each (n, dof); the rows known
        # before each stage as (k, n * dof) views, for the RK4 products of _rk4_tableau.
        self._rows = np.zeros((6, n, dof))
        self._known = [self._rows[:k].reshape(k, n * dof) for k in range(7)]
        self._stage = np.zeros((2, n, dof))      # a later stage's (q_s, qd_s)
        self._stage_flat = self._stage.reshape(2, n * dof)
        self._new = np.zeros((2, n, dof))        # the state after the sub-step
        self._new_flat = self._new.reshape(2, n * dof)
        # A stage's joint torques, per arm: [f_hand (3), 0 (3), q_s, qd_s, 1] times the map
        # [J (6 rows, LOCAL_WORLD_ALIGNED as Pinocchio returns it; zero for a remapped arm,
        # whose hand force acts in Pinocchio's coordinates); -K; -B; tau + K q_rest]
        # (_joint_torques).
        width = 7 + 2 * dof
        self._force = np.zeros((n, 3))
        self._torque_map = np.zeros((n, width, dof))
        self._torque_map[:, 6:6 + dof] = np.diag(-device._k)
        self._torque_map[:, 6 + dof:6 + 2 * dof] = np.diag(device._neg_b)
        self._jac = self._torque_map[:, :6]
        self._jac_linear = self._torque_map[:, :3]
        self._tau_const = self._torque_map[:, -1]
        self._tau_rows = np.zeros((n, dof))
        # Handle motion.
        self._position = np.zeros((n, 3))
        self._velocity = np.zeros((n, 3))
        # Where a stage's dynamics are evaluated: (q and qd (n, dof), their (dof, n) transposes,
        # each arm's angles, the arms' index in the batch) at the state and at a later stage's
        # state; step narrows the last two to the arms it integrates.
        self._at_state = (self._rows[0], self._rows[1], self._rows[0].T, self._rows[1].T,
                          list(self._rows[0]), slice(None))
        self._at_stage = (self._stage[0], self._stage[1], self._stage[0].T, self._stage[1].T,
                          list(self._stage[0]), slice(None))
        self._bind_model(device.model.copy())

        self._clock = np.zeros((2, n))           # time since reset, since the last sample, s
        self._time, self._since_sample = self._clock
        self._diverged = np.zeros(n, dtype=bool)
        self._any_diverged = False
        self._alive = np.ones(n, dtype=bool)
        self._live = np.zeros(n, dtype=bool)     # integrated this step: active, not diverged
        self._ok = np.zeros(n, dtype=bool)       # ... and finite after it
        self._ok_state = self._ok[None, :, None]
        self._q_measured = np.zeros((n, dof))
        self._qd_estimated = np.zeros((n, dof))
        self._alive_out = _read_only(self._alive)
        self._q_measured_out = _read_only(self._q_measured)
        self._qd_estimated_out = _read_only(self._qd_estimated)
        self._position_out = _read_only(self._position)
        self._velocity_out = _read_only(self._velocity)
        self._tableau_h = math.nan
        self._tableau: list[tuple[int, np.ndarray, np.ndarray]] = []
        self._final = np.zeros((2, 6))
        # The actuators (_actuated): commands waiting out the delay, the command the amplifiers
        # follow this period, and their output.
        self._delay = device.config.command_delay_samples
        self._amplifier_s = device.config.amplifier_time_constant_s
        self._ideal = self._delay == 0 and self._amplifier_s == 0.0
        self._waiting = np.zeros((self._delay, n, dof))
        self._command = np.zeros((n, dof))
        self._motor = np.zeros((n, dof))
        self._motor_mean = np.zeros((n, dof))
        self._gap = np.zeros((n, dof))
        self._lag_h = math.nan
        self._lag = (0.0, 0.0)
        self.reset()

    def _bind_model(self, model: pin.Model) -> None:
        """Simulate the arms with ``model`` (the batch's own; :meth:`ArmDevice.add_handle_mass`
        passes its new model to its batch): its workspace, the pool of
        ``pin.abaInParallel``, the view of the handle's world position in the workspace (which
        every Jacobian of the handle frame updates) and the dynamics on them. The arms keep
        their state."""
        self.model = model
        self.data = model.createData()
        self._pool = pin.ModelPool(model, self._THREADS)
        self._translation = self.data.oMf[self._frame].translation
        self._tree = (RigidTree.of(model, self._frame) if COMPILED and not self._identity
                      else None)
        self._every = np.arange(self.n)
        nb, dof = self._joint_map.shape
        self._dynamics_work = np.empty(dynamics_work_size(nb, dof))  # (the kernels' work space)
        if self._identity:
            self._acceleration = self._serial_acceleration()
        elif self._tree is not None:
            self._acceleration = self._tree_acceleration()
        else:
            self._acceleration = self._mapped_acceleration
        self._jacobian_at_state = False

    # -- state and sensing -------------------------------------------------------------------

    @property
    def q(self) -> np.ndarray:
        """True joint angles, rad, (n, dof) (a copy)."""
        return self._rows[0].copy()

    @property
    def qd(self) -> np.ndarray:
        """True joint velocities, rad/s, (n, dof) (a copy)."""
        return self._rows[1].copy()

    @property
    def q_measured(self) -> np.ndarray:
        """Encoder angles read by the last :meth:`sample` (or :meth:`reset`), rad, (n, dof)
        (a copy)."""
        return self._q_measured.copy()

    @property
    def qd_estimated(self) -> np.ndarray:
        """Velocity estimate of the last :meth:`sample` (zero after :meth:`reset`), rad/s,
        (n, dof) (a copy)."""
        return self._qd_estimated.copy()

    @property
    def time(self) -> np.ndarray:
        """Simulated time of each arm since :meth:`reset`, s, (n,) (a copy); an arm's time
        stops while it is inactive or diverged."""
        return self._time.copy()

    @property
    def diverged(self) -> np.ndarray:
        """Arms whose state became non-finite, (n,) bool (a copy). Such an arm is no longer
        integrated and keeps its last finite state, until :meth:`reset`."""
        return self._diverged.copy()

    def reset(self, q: Any = None, qd: Any = None) -> None:
        """Put every arm at rest or at the given state; its time, encoder reading (the
        quantised angles) and velocity estimate (zero) start again. An arm put at a non-finite
        state is diverged.

        Parameters
        ----------
        q : array_like, optional
            Joint angles, rad: (n, dof), or (dof,) for all arms; the config's home posture by
            default.
        qd : array_like, optional
            Joint velocities, rad/s, of the same shapes; zero by default.
        """
        rows = self._rows
        rows.fill(0.0)
        shape = (self.n, self.dof)
        rows[0] = np.broadcast_to(np.asarray(self._home if q is None else q, dtype=float), shape)
        if qd is not None:
            rows[1] = np.broadcast_to(np.asarray(qd, dtype=float), shape)
        self._clock.fill(0.0)
        self._diverged[:] = ~np.isfinite(rows[:2]).all(axis=(0, 2))
        self._any_diverged = bool(self._diverged.any())
        np.logical_not(self._diverged, out=self._alive)
        with np.errstate(invalid="ignore"):
            self._quantise(rows[0], self._q_measured)
        self._qd_estimated.fill(0.0)
        self._jacobian_at_state = False
        self._head = 0
        self._primed = False  # the first command fills the actuators (_actuated)
        self._new_period = True

    def _quantise(self, q: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Encoder angles of ``q`` (rad; joints last): whole counts of the encoder resolution,
        rounding half to even, into ``out`` (a new array if ``None``), which is returned.
        Non-finite angles pass through."""
        out = np.divide(q, self._resolution, out=out)
        np.rint(out, out=out)
        out *= self._resolution
        return out

    def sample(self) -> tuple[np.ndarray, np.ndarray]:
        """Read every arm's encoders and update its velocity estimate, as the controller does
        each tick: the quantised angles' backward difference over the arm's simulated time since
        its previous sample, through the device's first-order low-pass (cut-off ``f_c``: the
        estimate moves by ``1 - exp(-2 pi f_c dt)`` of the way to the difference; the raw
        difference without a filter).

        Returns
        -------
        q_measured : numpy.ndarray
            Quantised joint angles, rad, (n, dof).
        qd_estimated : numpy.ndarray
            Low-pass filtered backward-difference velocities, rad/s, (n, dof); an arm with no
            simulated time since its previous sample keeps its estimate.

        Both are read-only views of the batch's buffers, overwritten by the next :meth:`sample`
        or :meth:`reset`.
        """
        # (non-finite angles pass through; a diverged arm keeps its last finite state)
        _sample(self._rows[0], self._resolution, self._since_sample,
                -1.0 if self._filter_rad_s is None else self._filter_rad_s,
                self._q_measured, self._qd_estimated)
        self.next_period()
        return self._q_measured_out, self._qd_estimated_out

    def next_period(self) -> None:
        """Start a controller period: the next command the arms are stepped with is this
        period's (the actuators, :meth:`_actuated`, take it in; the sub-steps after it hold it).
        :meth:`sample` and :meth:`reset` call it: a controller reads the encoders once a period.
        A caller that steps an arm with actuators without sampling calls it each period."""
        self._new_period = True

    def _actuated(self, tau: Any, h: float) -> Any:
        """The motor torques held over the next sub-step of ``h`` s, given the controller's
        command ``tau`` (N m, (n, dof)).

        With ideal actuators (no ``command_delay_samples``, no ``amplifier_bandwidth_hz``) the
        command itself. Otherwise the first command after a :meth:`sample`
        (:meth:`next_period`, or :meth:`reset`) is this period's:
        it waits ``command_delay_samples`` periods (the command of that many periods ago goes to
        the amplifiers now and stays for the period), and the amplifiers' output follows it
        through a first-order lag of time constant ``1 / (2 pi f)``, exactly over each sub-step;
        the sub-step holds that output's mean over it. The first command after a
        :meth:`reset` is taken as the one the controller gave before it (a device's loop runs
        before a trial starts): it fills the waiting commands and the amplifiers' output, so
        that an arm held by its first command, gravity compensation for one, does not start
        with a gap. An arm's actuators run whether it is active or not (an inactive arm's
        state does not change; its commands still move through them).
        """
        if self._ideal:
            return tau
        if not self._primed:
            self._primed = True
            command = np.broadcast_to(tau, self._command.shape)
            self._waiting[:] = command
            np.copyto(self._motor, command)
        if self._new_period:
            self._new_period = False
            if self._delay:
                waiting = self._waiting[self._head]
                np.copyto(self._command, waiting)
                np.copyto(waiting, np.broadcast_to(tau, waiting.shape))
                self._head = (self._head + 1) % self._delay
            else:
                np.copyto(self._command, np.broadcast_to(tau, self._command.shape))
        if self._amplifier_s == 0.0:
            return self._command
        if h != self._lag_h:
            decay = math.exp(-h / self._amplifier_s)
            self._lag = (decay, (1.0 - decay) * self._amplifier_s / h)
            self._lag_h = h
        decay, mean = self._lag
        gap, motor = self._gap, self._motor
        np.subtract(motor, self._command, out=gap)            # output - command, at the start
        np.multiply(gap, mean, out=self._motor_mean)
        self._motor_mean += self._command                     # its mean over the sub-step
        np.multiply(gap, decay, out=motor)
        motor += self._command                                # and at the end
        return self._motor_mean

    def handle_motion(self) -> tuple[np.ndarray, np.ndarray]:
        """Position (m) and velocity (m/s) of every arm's handle at its true state, world axes.
        On a serial arm the Jacobians taken here serve the first stage of the next :meth:`step`
        (the hand force at this state needs them).

        Returns
        -------
        position, velocity : numpy.ndarray
            (n, 3) each; read-only views of the batch's buffers, overwritten by the next
            :meth:`handle_motion`.
        """
        model, data, frame, world = self.model, self.data, self._frame, pin.LOCAL_WORLD_ALIGNED
        jacobian, translation = pin.computeFrameJacobian, self._translation
        if self._identity:
            jacobians = []
            for q, p in zip(self._at_state[4], self._position):
                jacobians.append(jacobian(model, data, q, frame, world))
                p[...] = translation
            self._jac[...] = jacobians
            np.matmul(self._jac_linear, self._rows[1][:, :, None], out=self._velocity[:, :, None])
            self._jacobian_at_state = True
        elif self._tree is not None:
            tree = self._tree
            mapped_handle_motion(tree.parent, tree.rotation0, tree.translation0, tree.axis,
                                 tree.support, tree.frame_body, tree.frame_translation,
                                 self._rows[0], self._rows[1], self._joint_map, self._position,
                                 self._velocity)
        else:
            s = self._joint_map
            for q, qd, p, v in zip(self._rows[0], self._rows[1], self._position, self._velocity):
                jac = jacobian(model, data, s @ q, frame, world)
                p[...] = translation
                v[...] = jac[:3] @ (s @ qd)
        return self._position_out, self._velocity_out

    # -- simulation --------------------------------------------------------------------------

    def step(self, tau: Any, f_hand: Any, h: float, active: Any = None) -> np.ndarray:
        """Advance the active arms by one classical RK4 sub-step with the inputs held (no
        input checks).

        Parameters
        ----------
        tau : array_like
            Motor torques after saturation, N m, (n, dof).
        f_hand : array_like or None
            Force each hand applies at its handle, world frame, N, (n, 3); ``None`` for free
            handles (no Jacobians are taken).
        h : float
            Sub-step, s (positive).
        active : array_like of bool, optional
            Arms to integrate, (n,); all by default. An inactive arm's state, time and sensing
            do not change (its dynamics may still be evaluated, and discarded).

        Returns
        -------
        alive : numpy.ndarray
            (n,) bool: ``False`` for the arms that have diverged (their state became non-finite,
            inf or nan, in this or an earlier step; they keep their last finite state and are no
            longer integrated, see :attr:`diverged`). A read-only view of the batch's buffer,
            which later steps and :meth:`reset` update.
        """
        if h != self._tableau_h:
            self._set_tableau(h)
        diverged, live = self._diverged, self._live
        every = active is None and not self._any_diverged
        if not every:
            np.logical_not(diverged, out=live)
            if active is not None:
                live &= active
            live_arms = np.count_nonzero(live)
            if not live_arms:  # nothing to integrate
                return self._alive_out
            every = live_arms == self.n
        push = self._hold_inputs(self._actuated(tau, h), f_hand)
        at_state, at_stage = self._at_state, self._at_stage
        if not every:  # the Jacobians and, arm by arm, the dynamics of the live arms only
            arms = np.flatnonzero(live).tolist()
            at_state = at_state[:4] + ([at_state[4][i] for i in arms], arms)
            at_stage = at_stage[:4] + ([at_stage[4][i] for i in arms], arms)
        acceleration, new, stage = self._acceleration, self._new, self._stage_flat
        if every and self._tree is not None:  # the whole step in one kernel, the same operations
            (_, c1, _), (_, c2, _), (_, c3, _) = self._tableau
            finite = _tree_rk4_step(*self._tree.arrays, self._rows, self._stage, self._new,
                                    c1, c2, c3, self._final, self._force, self._torque_map,
                                    self._tau_rows, push, self._joint_map, self._dev_idx,
                                    self._every, self._dynamics_work)
        else:
            # The first stage is at the state, where handle_motion may have taken the Jacobians.
            acceleration(2, at_state, push and not self._jacobian_at_state)
            for row, coefficients, known in self._tableau:
                _rk4_combine(coefficients, known, stage)
                acceleration(row, at_stage, push)
            finite = _rk4_combine(self._final, self._known[6], self._new_flat)
        self._jacobian_at_state = False
        rows = self._rows
        if every and finite:
            rows[:2] = new
            self._clock += h
            return self._alive_out
        if every:
            live.fill(True)
        ok = self._ok
        np.logical_and(np.isfinite(new).all(axis=(0, 2)), live, out=ok)
        np.copyto(rows[:2], new, where=self._ok_state)
        diverged |= live & ~ok
        self._any_diverged = bool(diverged.any())
        np.logical_not(diverged, out=self._alive)
        np.add(self._clock, h, out=self._clock, where=ok)
        return self._alive_out

    def step_in_grip(self, tau: Any, anchor: Any, stiffness: Any, damping: Any, h: float,
                     grips: int, substeps: int) -> np.ndarray:
        """Advance every arm by ``grips`` parts of ``h`` seconds, each of ``substeps`` RK4
        sub-steps (:meth:`step`), with the motor torques held and each handle held by a grip:
        a spring and damper to ``anchor``. The grip's force is taken again at the start of each
        part and held over it, at the part's midpoint predicted from the handle's velocity,
        ``f = -(k (x + v h / 2 - anchor) + b v)``: a spring force held over the part as sampled
        at its start would lag by ``h / 2`` (a negative damping ``k h / 2``). A tree's arms take
        the whole advance in one kernel; the rest, and what follows a divergence, go part by
        part through :meth:`step` (the same operations).

        Parameters
        ----------
        tau : array_like
            Motor torques after saturation, N m, (n, dof).
        anchor : array_like
            Where each grip's spring rests, world frame, m, (n, 3).
        stiffness, damping : array_like
            Each grip's spring (N/m) and damper (N s/m), (n,).
        h : float
            A part, s.
        grips, substeps : int
            Parts, and RK4 sub-steps per part.

        Returns
        -------
        numpy.ndarray
            (n,) bool, as :meth:`step`: ``False`` for the arms that have diverged.
        """
        anchor = np.asarray(anchor, dtype=float).reshape(self.n, 3)
        k = np.asarray(stiffness, dtype=float).reshape(self.n)
        b = np.asarray(damping, dtype=float).reshape(self.n)
        h_sub = h / substeps
        done = 0
        if self._tree is not None and not self._any_diverged and self._amplifier_s == 0.0:
            # (the kernel holds one torque over the whole advance: not with an amplifier's lag)
            if h_sub != self._tableau_h:
                self._set_tableau(h_sub)
            tau = self._actuated(tau, h_sub)
            self._hold_inputs(tau, None)
            (_, c1, _), (_, c2, _), (_, c3, _) = self._tableau
            done = _grip_rk4_steps(*self._tree.arrays, self._rows, self._stage, self._new, c1,
                                   c2, c3, self._final, self._force, self._torque_map,
                                   self._tau_rows, self._joint_map, self._dev_idx, self._every,
                                   self._dynamics_work, self._position, self._velocity, anchor,
                                   k, b, h, grips, substeps, self._clock)
        force = self._force.copy()  # (the grip's force of a part the kernel broke off in)
        for index in range(done, grips * substeps):
            if index % substeps == 0:
                x, v = self.handle_motion()
                force = -(k[:, None] * (x + v * (h / 2.0) - anchor) + b[:, None] * v)
            self.step(tau, force if force.any() else None, h_sub)
        return self._alive_out

    def forward_dynamics(self, q: Any, qd: Any, tau: Any, f_hand: Any = None) -> np.ndarray:
        """Joint accelerations of every arm's plant (rad/s^2) at the given state and inputs, as
        :meth:`step` integrates them: motor torques, hand force, friction, damping and springs.
        The arms' state, time and sensing do not change.

        Parameters
        ----------
        q, qd : array_like
            Joint angles (rad) and velocities (rad/s), (n, dof), or (dof,) for all arms.
        tau : array_like
            Motor torques, N m, of the same shapes.
        f_hand : array_like or None
            Hand force at each handle, world frame, N, (n, 3) or (3,); ``None`` for free
            handles.

        Returns
        -------
        numpy.ndarray
            (n, dof), a new array.
        """
        shape = (self.n, self.dof)
        self._stage[0] = np.broadcast_to(np.asarray(q, dtype=float), shape)
        self._stage[1] = np.broadcast_to(np.asarray(qd, dtype=float), shape)
        push = self._hold_inputs(tau, f_hand)
        # Row 5 (the last stage's acceleration) is scratch between steps; the torque map's
        # Jacobians are no longer those of the state.
        self._jacobian_at_state = False
        self._acceleration(5, self._at_stage, push)
        return self._rows[5].copy()

    def _hold_inputs(self, tau: Any, f_hand: Any) -> bool:
        """Load the held motor torques (with the springs' rest torque) and hand forces into the
        torque map's inputs; whether there is a hand force."""
        if self._has_spring:
            np.add(tau, self._k_rest, out=self._tau_const)
        else:
            np.copyto(self._tau_const, tau)
        push = f_hand is not None
        np.copyto(self._force, f_hand if push else 0.0)
        return push

    def _set_tableau(self, h: float) -> None:
        """RK4 coefficients for sub-step ``h`` (s) on the batch's rows (:func:`_rk4_tableau`)."""
        stages, self._final = _rk4_tableau(h)
        self._tableau = [(k + 3, c, self._known[k + 3]) for k, c in enumerate(stages)]
        self._tableau_h = h

    def _serial_acceleration(self) -> Callable[[int, tuple, bool], None]:
        """The dynamics of serial arms for :meth:`step`: ``f(row, at, jacobian)`` writes the
        joint accelerations (rad/s^2) of all arms at ``at`` (:attr:`_at_state` or
        :attr:`_at_stage`) into ``_rows[row]``, first taking the handle Jacobians there (of the
        arms ``at`` lists) if ``jacobian`` (else the torque map holds them). A closure over the
        Pinocchio objects and buffers (at a few microseconds a stage, attribute lookups count):
        the Jacobians go into the map in one assignment of the list Pinocchio returns (cheaper
        than one numpy write per arm), then one kernel gives every arm's joint torques and one
        ``pin.abaInParallel`` the accelerations."""
        model, data, frame, world = self.model, self.data, self._frame, pin.LOCAL_WORLD_ALIGNED
        pool, threads = self._pool, self._THREADS
        jac, torque_map, force = self._jac, self._torque_map, self._force
        tau, tau_t = self._tau_rows, self._tau_rows.T
        # (dof, n) transposes of the C-ordered (n, dof) rows: column-major, as Pinocchio reads.
        rows_t = [row.T for row in self._rows]
        jacobian, aba, torques = pin.computeFrameJacobian, pin.abaInParallel, _joint_torques

        def acceleration(row: int, at: tuple, take_jacobian: bool) -> None:
            q, qd, q_t, qd_t, q_arms, arms = at
            if take_jacobian:
                jac[arms] = [jacobian(model, data, q_arm, frame, world) for q_arm in q_arms]
            torques(q, qd, force, torque_map, tau)
            aba(threads, pool, q_t, qd_t, tau_t, rows_t[row])

        return acceleration

    def _tree_acceleration(self) -> Callable[[int, tuple, bool], None]:
        """:meth:`_serial_acceleration` for a closed chain or remapped arm of revolute joints
        (:class:`~study.devices.rigid_tree.RigidTree`): one kernel for the joint torques, one
        for every arm's mass matrix, bias torques, hand Jacobian and reduced dynamics
        ``S^T M S q_dd = S^T (tau_theta - b)`` (:func:`~study.devices.rigid_tree.mapped_dynamics`,
        which equals Pinocchio's constrained dynamics to rounding)."""
        tree, every, work = self._tree.arrays, self._every, self._dynamics_work
        rows, force, torque_map, tau = self._rows, self._force, self._torque_map, self._tau_rows
        s, dev_idx = self._joint_map, self._dev_idx
        torques, dynamics = _joint_torques, mapped_dynamics

        def acceleration(row: int, at: tuple, push: bool) -> None:
            q, qd, _, _, _, arms = at
            torques(q, qd, force, torque_map, tau)
            dynamics(*tree, every if isinstance(arms, slice) else np.array(arms, dtype=np.intp),
                     q, qd, tau, force, push, s, dev_idx, rows[row], work)

        return acceleration

    def _mapped_acceleration(self, row: int, at: tuple, jacobian: bool) -> None:
        """:meth:`_serial_acceleration` for a closed chain or remapped arm (the arms ``at``
        lists): in Pinocchio's coordinates ``theta = S q``, the device joints' torques on the
        motor joints, the hand's torque ``J(theta)^T f`` there (``jacobian``: whether there is a
        hand force), and on a closed chain the loop as the constraint ``C theta_dd = 0``. The
        coordinates and torques of all the arms are mapped at once; Pinocchio's Jacobian and
        dynamics are taken arm by arm."""
        q, qd, _, _, _, arms = at
        # (the map's J rows are zero: the hand's torque is added below)
        _joint_torques(q, qd, self._force, self._torque_map, self._tau_rows)
        model, data, frame = self.model, self.data, self._frame
        s, dev_idx = self._joint_map, self._dev_idx
        constraint, drift = self._constraint, self._constraint_drift
        closed = constraint.shape[0] > 0
        which = slice(None) if isinstance(arms, slice) else arms
        with np.errstate(invalid="ignore", over="ignore"):  # a diverging arm's state is inf/nan
            theta = q[which] @ s.T
            theta_d = qd[which] @ s.T
            torque = self._tau_rows[which] @ self._place.T
            if jacobian:
                world, jac = pin.LOCAL_WORLD_ALIGNED, pin.computeFrameJacobian
                linear = np.array([jac(model, data, t, frame, world)[:3] for t in theta])
                torque += np.einsum("akj,ak->aj", linear, self._force[which])
            if closed:
                dynamics = pin.forwardDynamics
                acc = [dynamics(model, data, t, v, f, constraint, drift)
                       for t, v, f in zip(theta, theta_d, torque)]
            else:
                acc = [pin.aba(model, data, t, v, f) for t, v, f in zip(theta, theta_d, torque)]
            if acc:
                self._rows[row][which] = np.array(acc)[:, dev_idx]


@kernel
def _joint_torques(q, qd, force, torque_map, tau):
    """Joint torques of a stage, arm by arm: ``[f_hand, 0, q, qd, 1]`` times the arm's torque
    map ``[J (6 rows); -K; -B; tau + K q_rest]`` (:class:`ArmBatch`), N m."""
    arms, dof = q.shape
    for i in range(arms):
        m = torque_map[i]
        for c in range(dof):
            t = force[i, 0] * m[0, c] + force[i, 1] * m[1, c] + force[i, 2] * m[2, c]
            for j in range(dof):
                t += q[i, j] * m[6 + j, c] + qd[i, j] * m[6 + dof + j, c]
            tau[i, c] = t + m[6 + 2 * dof, c]


@kernel
def _rk4_combine(coefficients, known, out):
    """``out = coefficients @ known`` (RK4 rows, :func:`_rk4_tableau`); whether it is all
    finite."""
    finite = True
    for a in range(coefficients.shape[0]):
        for m in range(known.shape[1]):
            value = 0.0
            for k in range(known.shape[0]):
                value += coefficients[a, k] * known[k, m]
            out[a, m] = value
            finite = finite and np.isfinite(value)
    return finite


@kernel
def _tree_rk4_step(parent, rotation0, translation0, axis, mass, lever, inertia, armature,
                   gravity, support, frame_body, frame_translation, rows, stage, new, c1, c2, c3,
                   final, force, torque_map, tau, push, s, dev_idx, every, work):
    """One RK4 sub-step of every arm of a tree batch, as :meth:`ArmBatch.step` does it stage by
    stage (the same kernels, in the same order): the accelerations at the state into
    ``rows[2]``, each later stage's state ``c_k @ rows[:k + 3]`` into ``stage`` and its
    accelerations into ``rows[k + 3]``, and the update ``final @ rows`` into ``new``; whether
    the update is all finite. ``work``: :func:`~study.devices.rigid_tree.mapped_dynamics`'s work
    space, shared by the four stages."""
    n, dof = rows.shape[1], rows.shape[2]
    known = rows.reshape(6, n * dof)
    flat_stage = stage.reshape(2, n * dof)
    _joint_torques(rows[0], rows[1], force, torque_map, tau)
    mapped_dynamics(parent, rotation0, translation0, axis, mass, lever, inertia, armature,
                    gravity, support, frame_body, frame_translation, every, rows[0], rows[1],
                    tau, force, push, s, dev_idx, rows[2], work)
    for k in range(3):
        coefficients = c1 if k == 0 else (c2 if k == 1 else c3)
        _rk4_combine(coefficients, known[:k + 3], flat_stage)
        _joint_torques(stage[0], stage[1], force, torque_map, tau)
        mapped_dynamics(parent, rotation0, translation0, axis, mass, lever, inertia, armature,
                        gravity, support, frame_body, frame_translation, every, stage[0],
                        stage[1], tau, force, push, s, dev_idx, rows[k + 3], work)
    return _rk4_combine(final, known, new.reshape(2, n * dof))


@kernel
def _grip_rk4_steps(parent, rotation0, translation0, axis, mass, lever, inertia, armature,
                    gravity, support, frame_body, frame_translation, rows, stage, new, c1, c2, c3,
                    final, force, torque_map, tau, s, dev_idx, every, work, position, velocity,
                    anchor, stiffness, damping, h, grips, substeps, clock):
    """:meth:`ArmBatch.step_in_grip` on a tree's arms, all live, in one call: for each of
    ``grips`` parts the handles' motion (:func:`~study.devices.rigid_tree.mapped_handle_motion`)
    and the grips' force into ``force``, then ``substeps`` of :func:`_tree_rk4_step`, each
    finite update taken into ``rows`` and the ``clock``. Returns the sub-steps taken: fewer
    than ``grips * substeps`` when an update was not finite (that one is not taken)."""
    n, dof = rows.shape[1], rows.shape[2]
    h_sub = h / substeps
    done = 0
    for g in range(grips):
        mapped_handle_motion(parent, rotation0, translation0, axis, support, frame_body,
                             frame_translation, rows[0], rows[1], s, position, velocity)
        push = False
        for i in range(n):
            for r in range(3):
                x, v = position[i, r], velocity[i, r]
                f = -(stiffness[i] * (x + v * (h / 2.0) - anchor[i, r]) + damping[i] * v)
                force[i, r] = f
                push = push or f != 0.0
        for _ in range(substeps):
            if not _tree_rk4_step(parent, rotation0, translation0, axis, mass, lever, inertia,
                                  armature, gravity, support, frame_body, frame_translation,
                                  rows, stage, new, c1, c2, c3, final, force, torque_map, tau,
                                  push, s, dev_idx, every, work):
                return done
            for i in range(n):
                for j in range(dof):
                    rows[0, i, j] = new[0, i, j]
                    rows[1, i, j] = new[1, i, j]
                clock[0, i] += h_sub
                clock[1, i] += h_sub
            done += 1
    return done


@kernel
def _sample(q, resolution, since, filter_rad_s, measured, estimate):
    """:meth:`ArmBatch.sample` arm by arm: the encoder angles of ``q`` (whole counts of
    ``resolution``, half to even) into ``measured``, and for every arm with simulated time
    ``since`` its last sample (s, then zeroed) the backward difference into ``estimate``,
    through the first-order low-pass ``filter_rad_s`` (rad/s; negative: none)."""
    arms, dof = q.shape
    for i in range(arms):
        dt = since[i]
        moved = dt > 0.0
        alpha = -math.expm1(-filter_rad_s * dt) if moved and filter_rad_s >= 0.0 else 1.0
        for j in range(dof):
            angle = np.rint(q[i, j] / resolution[j]) * resolution[j]
            if moved:
                rate = (angle - measured[i, j]) / dt
                if filter_rad_s >= 0.0:
                    estimate[i, j] += (rate - estimate[i, j]) * alpha
                else:
                    estimate[i, j] = rate
            measured[i, j] = angle
        since[i] = 0.0


def _read_only(array: np.ndarray) -> np.ndarray:
    """A view of ``array`` that cannot be written through."""
    view = array.view()
    view.flags.writeable = False
    return view
