"""Controller stages of a multi-joint haptic arm, composed as a chain from a protocol.

The control scheme of ``004_c3ba82d0c61c859a.txt`` (Sect. 3.1, Figs. 3, 5 and 6): a model-based
compensation of the arm's inertia and viscous friction (Eq. 4), a proportional-derivative virtual
coupling between the handle and the virtual object with gains normalised by the object's mass, a
time-domain passivity observer/controller as a safeguard (Hannaford and Ryu 2002), and a low-pass
on the sum before it is sent to the device. A protocol writes the chain as a list of stages::

    controller:
      rate_hz: 1000
      chain:
        - {stage: gravity_compensation}
        - {stage: model_based_compensation, mu: [3.0, 0.0, 0.0]}
        - {stage: pd_coupling, natural_frequency_hz: 10, damping_ratio: 0.7}
        - {stage: passivity_controller}
        - {stage: low_pass, cutoff_hz: 100}

and every field of every stage is a parameter a factor can bind (``controller.chain[1].mu[0]``).

The tick. Each controller sample :meth:`ControllerChain.compute` receives the measured joint
state (encoder angles ``q`` and the velocity estimate ``qd``) and the virtual object's state from
the environment. From ``q`` it evaluates, once for all stages, the handle position ``x_h``, the
handle Jacobian ``J`` (linear part, world axes) and the handle velocity ``v_h = J qd``. The stages
then run in the order of the chain on two accumulators: the joint torques ``tau`` of the model
terms (gravity, Eq. 4), and the Cartesian force ``f_port`` on the handle at the port between the
virtual environment and the device, which the virtual couplings add to and the passivity
controller modifies. A low-pass filters both (it sits, as in 004 Fig. 3, on the sum of both
actions). After the last stage the command is ``tau + J^T (f_port + f_guide)``, with the force of
a task's virtual guide (for example the pick-and-place task's
:class:`~study.tasks.pick_and_place.guide.HandleGuide`; none by default), saturated at the device's torque
limits; whatever saturation cuts is taken off the port force (the guide is delivered whole), and
the passivity observer books the energy of the port force so delivered. The result, :class:`ChainOutput`, holds the
command and its decomposition into handle forces (004, Table 2 and Fig. 8: damping compensation,
inertia compensation, force of the virtual object, total control effort ``F_HI``). A joint torque
``tau`` is reported as the handle force ``P tau`` with ``P = (J J^T)^-1 J``: the force whose
``J^T`` is ``tau`` for a non-redundant arm (``P = J^-T``), its least-squares value for a
redundant one. ``P J^T = I``, so a Cartesian force is reported unchanged.

The stages live by family: compensation (:mod:`study.control.compensation`), couplings
(:mod:`study.control.couplings`), the passivity observer/controller
(:mod:`study.control.passivity`) and filters (:mod:`study.control.filters`); every stage kind is
registered in :mod:`study.control.registry`, through which a lab's package adds its own.

Batches. The loop runs at 1 kHz in Python, where a call costs about as much whether it works on
three numbers or on fifty, and as much as a Pinocchio call (``benchmarks/trial_loop.py`` prints
the latter, 1 to 3 us). A chain therefore runs a batch
of trials in lockstep: every array has a leading trial axis, the model terms are one batched
Pinocchio call (``pin.rneaInParallel``), and each stage's arithmetic is one compiled kernel that
loops over the trials, so a trial's share of the interpreter's cost falls with the batch's size.
The kernels keep the order of the floating-point operations the formulas are written in
(:mod:`study.kernels`). The trials of a batch may differ in every parameter (the conditions
of a study) but not in the stages or their kinds (:func:`chain_structure`). One configuration is
a batch of one whose arrays are seen without the trial axis. No configuration object or dict is
built per tick; the chain's arrays are allocated once (Pinocchio returns each Jacobian as a new
array).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from study.control.batching import as_batch
from study.control.chain_config import chain_structure, structure_difference
from study.control.contract import StageContext
from study.control.registry import stage_spec
from study.control.tick import ChainOutput, Tick, _Model
from study.devices.rigid_tree import mapped_frame_jacobian
from study.kernels import kernel
from study.plugins import resolve

__all__ = ["ControllerChain"]


@kernel
def _begin_tick(jac, qd, v_h, command, tau_parts, port_parts):
    """The handle velocities ``J qd`` (m/s), and the tick's accumulators emptied."""
    for i in range(jac.shape[0]):
        for r in range(3):
            v = 0.0
            for c in range(jac.shape[2]):
                v += jac[i, r, c] * qd[i, c]
            v_h[i, r] = v
    command[...] = 0.0
    tau_parts[...] = 0.0
    port_parts[...] = 0.0


class ControllerChain:
    """The stages of a :class:`~study.control.chain_config.ControllerChainConfig`, run each tick on one arm device or on a
    batch of trials on copies of it.

    A batch runs many trials (the trials of one participant, say) in lockstep: one tick of all of
    them is one batched Pinocchio call (``pin.rneaInParallel``) per model term, the handle
    Jacobians trial by trial, and one compiled kernel (numba) per stage that loops over the
    trials, so the interpreter's cost per call is shared.
    The trials' configurations must have the same :func:`chain_structure`; their parameters may
    differ.

    Parameters
    ----------
    config : ControllerChainConfig or sequence of them
        Rate and stages: one configuration (arrays of one trial in and out) or one per trial of
        a batch (arrays with a leading trial axis).
    device : study.devices.arm.ArmDevice
        The arm: its Pinocchio model, joint map, handle frame and torque limits are used.
    object_mass_kg : float or sequence of float, optional
        Mass of the virtual object (per trial, or one for all), kg, for couplings normalised by
        it.
    guide : object, optional
        A virtual guide of the task, added to the command after the stages and before
        saturation (not a port force: the passivity observer does not book it).

    Attributes
    ----------
    stages : list
        The stage objects, in the order of the chain.
    output : ChainOutput
        The arrays :meth:`compute` fills (the same object every tick).
    needs_object : bool
        Whether a coupling stage reads the virtual object's state.
    trials : int
        Number of trials in the batch (1 for one configuration).
    """

    def __init__(self, config: Any, device: Any, object_mass_kg: Any = None,
                 guide: Any = None) -> None:
        configs, single = as_batch(config)
        self._has_guide = guide is not None
        self._guide_terms = guide.terms if guide is not None else np.zeros(10)
        structure = chain_structure(configs[0])
        for trial, other in enumerate(configs[1:], start=2):
            if chain_structure(other) != structure:
                kinds = ", ".join(sorted({f"{s.stage}.{f}" for s in configs[0].chain
                                          for f in stage_spec(s.stage).shaping_fields}))
                raise ValueError("a batch of trials needs the same controller rate, velocity "
                                 f"filter, stages and stage kinds ({kinds or 'none'}) in every "
                                 f"trial; trial {trial} differs from trial 1 in "
                                 f"{structure_difference(configs[0], other)}")
        self.config = configs[0]
        self.period_s = self.config.period_s
        self.trials = trials = len(configs)
        self._single = single
        model = _Model(device, trials)
        self._m = model
        n = model.n
        self._w = Tick(trials, n, model.nv, model.identity)
        self.output = ChainOutput(self._w, single)
        self.force_parts = self._w.force_parts
        """The handle forces of gravity, damping and inertia compensation and of the saturated
        command, trials x 4 x 3, N (the same array every tick; ``output`` views it)."""
        self.port_parts = self._w.port_parts
        """The couplings' and the passivity controller's forces on the handle, trials x 2 x 3,
        N (the same array every tick; ``output`` views it)."""
        self._limit = np.asarray(device.config.torque_limit, dtype=float).copy()
        if self._limit.shape != (n,):
            raise ValueError(f"torque_limit has {self._limit.size} values for {n} joints")
        context = StageContext(model=model, tick=self._w, period_s=self.period_s, trials=trials,
                               object_mass_kg=object_mass_kg,
                               coupling_stiffness=np.zeros(trials))
        self.stages: list[Any] = []
        for i, first in enumerate(self.config.chain):
            cfgs = [c.chain[i] for c in configs]
            stage_class = resolve(stage_spec(first.stage).implementation)
            stage = stage_class.build(cfgs[0] if single else cfgs, context)
            stiffness = getattr(stage, "coupling_stiffness_n_per_m", None)
            if stiffness is not None:
                context.coupling_stiffness = context.coupling_stiffness + stiffness
            self.stages.append(stage)
        self._apply = [stage.apply for stage in self.stages]
        self._needs_sensor = any(getattr(c, "needs_force_sensor", False)
                                 for c in self.config.chain)
        self._deliver = [stage.deliver for stage in self.stages if hasattr(stage, "deliver")]
        self.needs_object = any(hasattr(s, "coupling_stiffness_n_per_m") for s in self.stages)
        # a stage whose port force acts inside the coupling (the passivity controller on the
        # coupling's port): the object feels it too
        self._object_feels_passivity = any(getattr(s, "observes_coupling", False)
                                           for s in self.stages)
        self.coupling_stiffness = context.coupling_stiffness
        """Total stiffness of the chain's couplings per trial, N/m (N values)."""

    def reset(self) -> None:
        """Reset every stage's state (filters, acceleration estimate, passivity observer)."""
        for stage in self.stages:
            stage.reset()
        self._w.passivity_energy.fill(0.0)
        self._w.passivity_alpha.fill(0.0)

    def compute(self, q: Any, qd: Any, object_position: Any = None,
                object_velocity: Any = None, sensed_force: Any = None,
                applied_torque: Any = None) -> ChainOutput:
        """Run one tick.

        Parameters
        ----------
        q, qd : array_like
            Measured joint angles (rad) and estimated joint velocities (rad/s): one trial's, or
            N x joints for a batch.
        object_position, object_velocity : array_like, optional
            Position (m) and velocity (m/s) of the virtual object's grasp point, world axes (3
            values, or N x 3); required when the chain has a coupling stage.
        sensed_force, applied_torque : array_like, optional
            The handle force sensor's reading (force of the handle on the hand, N, world axes)
            and the motor torques applied over the last period (N m); required when a stage
            reads the sensor (:attr:`~study.control.contract.StageConfig.needs_force_sensor`).

        Returns
        -------
        ChainOutput
            :attr:`output`, filled for this tick.
        """
        w = self._w
        m = self._m
        w.q[...] = q  # (one trial's vector broadcasts into its row)
        w.qd[...] = qd
        if not m.identity:
            np.matmul(w.q, m.s.T, out=w.theta)
            np.matmul(w.qd, m.s.T, out=w.theta_d)
        model, data, frame, jac, x_h = m.model, m.data, m.frame, w.jac, w.x_h
        translation, jacobian = m.translation, pin.computeFrameJacobian
        world = pin.LOCAL_WORLD_ALIGNED
        if m.identity:
            jac6 = w.jac6
            for i, theta in enumerate(w.theta_rows):
                jac6[i] = jacobian(model, data, theta, frame, world)
                x_h[i] = translation
        elif m.tree is not None:
            tree = m.tree
            mapped_frame_jacobian(tree.parent, tree.rotation0, tree.translation0, tree.axis,
                                  tree.support, tree.frame_body, tree.frame_translation,
                                  w.theta, m.s, x_h, jac)
        else:
            for i, theta in enumerate(w.theta_rows):
                jac[i] = jacobian(model, data, theta, frame, world)[:3] @ m.s
                x_h[i] = translation
        if object_position is not None and object_velocity is not None:
            w.x_o[...] = object_position
            w.v_o[...] = object_velocity
            w.has_object = True
        else:
            w.has_object = False
        if sensed_force is not None and applied_torque is not None:
            w.f_sensor[...] = sensed_force
            w.tau_applied[...] = applied_torque
            w.has_sensor = True
        else:
            w.has_sensor = False
        if self._needs_sensor and not w.has_sensor:
            raise ValueError("a stage of this chain reads the handle force sensor: compute() "
                             "needs sensed_force and applied_torque")
        _begin_tick(jac, w.qd, w.v_h, w.command, w.tau_parts, w.port_parts)
        for apply in self._apply:
            apply(w)

        # Command tau + J^T (f_port + f_guide), saturated joint by joint; the handle forces.
        _command(w.f, w.x_h, w.v_h, self._has_guide, self._guide_terms, w.jac, w.tau,
                 self._limit, w.tau_parts, w.tau_requested, w.saturated, w.p, w.force_parts,
                 w.force_guide, w.force_coupling, w.force_passivity, w.force_object,
                 self._object_feels_passivity, w.scratch)
        for deliver in self._deliver:
            deliver(w)
        return self.output


@kernel
def _cofactors3(a: np.ndarray, out: np.ndarray) -> float:
    """Cofactor matrix of the 3 x 3 ``a`` into ``out`` (row ``r``: the cross product of rows
    ``r + 1`` and ``r + 2``, cyclic, so ``a @ out.T = det(a) I``); returns ``det(a)``."""
    for r in range(3):
        r1, r2 = (r + 1) % 3, (r + 2) % 3
        for c in range(3):
            c1, c2 = (c + 1) % 3, (c + 2) % 3
            out[r, c] = a[r1, c1] * a[r2, c2] - a[r1, c2] * a[r2, c1]
    return a[0, 0] * out[0, 0] + a[0, 1] * out[0, 1] + a[0, 2] * out[0, 2]


@kernel
def _command(f, x_h, v_h, has_guide, guide, jac, tau, limit, tau_parts, tau_req, saturated, p,
             force_parts, force_guide, force_coupling, force_passivity, force_object,
             object_feels_passivity, scratch):
    """The end of a tick of :meth:`ControllerChain.compute`, trial by trial: the guide's force,
    the command ``tau + J^T (f_port + f_guide)``, the force map ``P = (J J^T)^-1 J`` (``J^-T``
    for three joints; least squares at a singular posture), saturation joint by joint (its cut
    taken off the port force ``f``), the handle forces of the torque parts and the force on the
    object."""
    trials, _, n = jac.shape
    a, cof = scratch[0], scratch[1]
    for i in range(trials):
        j = jac[i]
        if has_guide:  # -(K (n . x - offset) + B n . v) n
            push = (x_h[i, 0] * guide[0] + x_h[i, 1] * guide[1] + x_h[i, 2] * guide[2]
                    + (v_h[i, 0] * guide[3] + v_h[i, 1] * guide[4] + v_h[i, 2] * guide[5]))
            push -= guide[6]
            for r in range(3):
                force_guide[i, r] = push * guide[7 + r]
        for c in range(n):
            s = 0.0
            for r in range(3):
                s += (f[i, r] + force_guide[i, r]) * j[r, c]
            tau_req[i, c] = s + tau[i, c]
        # the force map
        if n == 3:
            det = _cofactors3(j, cof)  # det(J) J^-T
            squares = 0.0
            for r in range(3):
                for c in range(3):
                    squares += j[r, c] * j[r, c]
            # det(J J^T) = det(J)^2 against (|J|_F^2 / 3)^3: a posture-relative threshold
            regular = det * det * 27e12 > squares * squares * squares
            if regular:
                for r in range(3):
                    for c in range(3):
                        p[i, r, c] = cof[r, c] / det
        else:
            for r in range(3):
                for c in range(3):
                    s = 0.0
                    for k in range(n):
                        s += j[r, k] * j[c, k]
                    a[r, c] = s
            det = _cofactors3(a, cof)  # symmetric: det(A) A^-1
            scale = (a[0, 0] + a[1, 1] + a[2, 2]) / 3.0
            regular = det > 1e-12 * scale * scale * scale
            if regular:
                for r in range(3):
                    for k in range(n):
                        s = 0.0
                        for c in range(3):
                            s += cof[r, c] / det * j[c, k]
                        p[i, r, k] = s
        if not regular:  # a singular posture (rare): least squares
            p[i] = np.linalg.pinv(np.ascontiguousarray(j.T))
        # saturation (a nan passes through, and counts as cut)
        any_cut = False
        for c in range(n):
            requested = tau_req[i, c]
            sent = requested
            if sent < -limit[c]:
                sent = -limit[c]
            if sent > limit[c]:
                sent = limit[c]
            tau_parts[i, c, 3] = sent
            any_cut = any_cut or sent != requested
        saturated[i] = any_cut
        if any_cut:  # the cut comes off the port force: the observer books what is sent
            for r in range(3):
                s = 0.0
                for c in range(n):
                    s += p[i, r, c] * (tau_parts[i, c, 3] - tau_req[i, c])
                f[i, r] += s
        for part in range(4):
            for r in range(3):
                s = 0.0
                for c in range(n):
                    s += tau_parts[i, c, part] * p[i, r, c]
                force_parts[i, part, r] = s
        for r in range(3):
            if object_feels_passivity:  # the controller's damping is inside the coupling
                force_object[i, r] = -(force_coupling[i, r] + force_passivity[i, r])
            else:
                force_object[i, r] = -force_coupling[i, r]

