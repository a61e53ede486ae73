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
a task's virtual guide (:class:`HandleGuide`, none by default), saturated at the device's torque
limits; whatever saturation cuts is taken off the port force (the guide is delivered whole), and
the passivity observer books the energy of the port force so delivered. The result, :class:`ChainOutput`, holds the
command and its decomposition into handle forces (004, Table 2 and Fig. 8: damping compensation,
inertia compensation, force of the virtual object, total control effort ``F_HI``). A joint torque
``tau`` is reported as the handle force ``P tau`` with ``P = (J J^T)^-1 J``: the force whose
``J^T`` is ``tau`` for a non-redundant arm (``P = J^-T``), its least-squares value for a
redundant one. ``P J^T = I``, so a Cartesian force is reported unchanged.

Eq. 4 and the axes of ``mu``. 004 writes the compensation torques of its three positioning axes
as ``tau* = d/dt dT/dqd - dT/dq + mu qd_v`` with ``T`` the arm's kinetic energy, and gives ``mu``
per axis in kg/s (Sect. 3.2: ``mu_1 = mu_2 = mu_3 = 3 kg s^-1``). With ``T = 1/2 qd^T M(q) qd``,
the first two terms are exactly ``M(q) qdd + C(q, qd) qd`` (Lagrange; no gravity: ``T`` is kinetic
energy only). :class:`ModelBasedCompensation` computes them in one call of Pinocchio's RNEA on a
copy of the device model with gravity set to zero, ``rnea(q, qd, qdd_hat) = M qdd_hat + C qd``
(rotor armature included), with ``q`` and ``qd`` measured and ``qdd_hat`` estimated: the backward
difference of successive velocity estimates, low-pass filtered (first order, cut-off
``acceleration_filter_hz``, exact discretisation). 004 does not say how it obtains the
acceleration. ``kg/s`` is a linear damping, and 004 reports the compensation per X, Y and Z axis
(Table 2, Fig. 8) through a device whose interface is Cartesian, joint and Cartesian spaces being
linked "thanks to the jacobian matrix of the HI" (Fig. 2). The default reading, ``space:
cartesian``, is therefore a viscous force ``f = diag(mu) v_h`` along the world axes of the handle,
rendered as ``tau = J^T diag(mu) J qd``: the damping felt at the handle drops by exactly ``mu_i``
on axis ``i`` and nowhere else. Two joint-space readings are also offered, for the literal
``mu qd_v`` of Eq. 4: ``space: joint`` is ``tau_i = mu_i qd_i`` (``mu`` in N m s/rad, which
cancels a known joint friction exactly), and ``space: joint_at_handle`` is ``tau_i = mu_i
|J_i(q)|^2 qd_i`` with ``J_i`` the handle Jacobian's column ``i`` (``mu`` in kg/s: the viscous
force ``mu_i`` times the handle velocity produced by axis ``i`` alone, taken back to that axis;
``|J_i|`` is the handle's distance from a revolute axis), the mapping by which
``device_models/virtuose_6d_positioning.yaml`` turns 004's 3 kg/s into joint friction.

Virtual couplings. 004 drives the object with a PD controller whose "gains have been normalized
with regard to the mass of the virtual object" (Sect. 3.1, Fig. 3), chosen "stiff enough with a
reasonable overshoot". :class:`PDCoupling` reads this as ``K = m w^2`` and ``B = 2 zeta m w``: the
object (mass ``m``) follows the handle as a second-order system of natural frequency ``w`` and
damping ratio ``zeta`` (overshoot ``exp(-pi zeta / sqrt(1 - zeta^2))``) whatever its mass. Gravity
acts on the object in the environment, outside the coupling (004, Sect. 3.1). The force on the
handle is ``K (x_o - x_h) + B (v_o - v_h)``; the environment applies the equal and opposite force
to the object. :class:`DamperCoupling` and :class:`SpringDamperCoupling` are the same element
with absolute gains (N s/m, N/m).

Passivity. :class:`PassivityController` is the time-domain passivity observer/controller of
Hannaford and Ryu (2002) in impedance causality, by default on the port between the virtual
environment and the device (004, Fig. 6: "alpha ... is applied to virtual power between the
simulation and the HI"): the model-based compensation is deliberately active (it cancels
physical friction) and is not on that port. A sampled coupling also generates energy inside the
virtual environment, which the light object carries and the device's port hardly sees;
``observe: coupling`` puts the observer on the coupling's two-port instead (exact work of the
held forces at both ends, the springs' stored energy known) and its damping inside the coupling.
See the class for both variants.

Batches. The loop runs at 1 kHz in Python, where a call costs about as much whether it works on
three numbers or on fifty, and as much as a Pinocchio call (``benchmarks/trial_loop.py`` prints
the latter, 1 to 3 us). A chain therefore runs a batch
of trials in lockstep: every array has a leading trial axis, the model terms are one batched
Pinocchio call (``pin.rneaInParallel``), and each stage's arithmetic is one compiled kernel that
loops over the trials, so a trial's share of the interpreter's cost falls with the batch's size.
The kernels keep the order of the floating-point operations the formulas are written in
(:mod:`study.sim.kernels`). The trials of a batch may differ in every parameter (the conditions
of a study) but not in the stages or their kinds (:func:`chain_structure`). One configuration is
a batch of one whose arrays are seen without the trial axis. No configuration object or dict is
built per tick; the chain's arrays are allocated once (Pinocchio returns each Jacobian as a new
array).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import numpy as np
import pinocchio as pin
from pydantic import BaseModel, ConfigDict, Field, model_validator

from study.sim.controller import ControllerConfig
from study.sim.kernels import kernel

__all__ = [
    "ChainOutput",
    "ControllerChain",
    "ControllerChainConfig",
    "DamperCoupling",
    "DamperCouplingConfig",
    "GravityCompensation",
    "GravityCompensationConfig",
    "HandleGuide",
    "LowPass",
    "LowPassConfig",
    "ModelBasedCompensation",
    "ModelBasedCompensationConfig",
    "PDCoupling",
    "PDCouplingConfig",
    "PassivityController",
    "PassivityControllerConfig",
    "SpringDamperCoupling",
    "SpringDamperCouplingConfig",
    "StageConfig",
    "chain_structure",
]

_Finite = Annotated[float, Field(allow_inf_nan=False)]
_NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
_Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]

_FROZEN = ConfigDict(extra="forbid", frozen=True)


# -- stage configurations -------------------------------------------------------------------


class GravityCompensationConfig(BaseModel):
    """Gravity compensation from the device model: ``tau = gain g(q)``."""

    model_config = _FROZEN

    stage: Literal["gravity_compensation"] = Field(
        "gravity_compensation", description="Stage kind.")
    gain: _NonNegative = Field(1.0, description="Fraction of the model's gravity torques "
                                                "compensated (1: all).")


class ModelBasedCompensationConfig(BaseModel):
    """Model-based compensation of inertia and viscous friction (004, Eq. 4)."""

    model_config = _FROZEN

    stage: Literal["model_based_compensation"] = Field(
        "model_based_compensation", description="Stage kind.")
    mu: tuple[_NonNegative, ...] = Field(
        (0.0, 0.0, 0.0),
        description="Viscous friction compensated per axis: kg/s (N s/m) along the world axes x, "
                    "y, z of the handle for space 'cartesian' (3 values) and per device joint "
                    "for 'joint_at_handle'; N m s/rad per device joint for 'joint'.")
    space: Literal["cartesian", "joint", "joint_at_handle"] = Field(
        "cartesian",
        description="Axes of mu: 'cartesian' tau = J^T diag(mu) J qd; 'joint' tau_i = mu_i qd_i; "
                    "'joint_at_handle' tau_i = mu_i |J_i|^2 qd_i.")
    inertia_gain: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] = Field(
        1.0, description="Fraction of M(q) qdd_hat compensated (1: Eq. 4 as written; 0: none).")
    coriolis: bool = Field(True, description="Compensate the Coriolis and centrifugal torques "
                                             "C(q, qd) qd of Eq. 4.")
    acceleration_filter_hz: _Positive = Field(
        20.0, description="Cut-off of the first-order low-pass on the differentiated velocity "
                          "estimate that gives qdd_hat, Hz (estimate; 004 does not say).")


class PDCouplingConfig(BaseModel):
    """PD virtual coupling with gains normalised by the object mass (004, Sect. 3.1, Fig. 3)."""

    model_config = _FROZEN

    stage: Literal["pd_coupling"] = Field("pd_coupling", description="Stage kind.")
    natural_frequency_hz: _Positive = Field(
        10.0, description="Natural frequency w / 2 pi of the object following the handle, Hz "
                          "(K = m w^2; estimate, 004 gives no value).")
    damping_ratio: _NonNegative = Field(
        0.7, description="Damping ratio zeta of the object following the handle (B = 2 zeta m w; "
                         "0.7: 4.6 % overshoot; estimate, 004 gives no value).")
    mass_kg: _Positive | None = Field(
        None, description="Object mass m the gains are normalised by, kg; null: the object mass "
                          "given to the chain by the environment.")


class DamperCouplingConfig(BaseModel):
    """Pure damper between the handle and the virtual object."""

    model_config = _FROZEN

    stage: Literal["damper_coupling"] = Field("damper_coupling", description="Stage kind.")
    damping: _NonNegative = Field(description="Coupling damping B, N s/m.")


class SpringDamperCouplingConfig(BaseModel):
    """Spring and damper in parallel between the handle and the virtual object."""

    model_config = _FROZEN

    stage: Literal["spring_damper_coupling"] = Field(
        "spring_damper_coupling", description="Stage kind.")
    stiffness: _NonNegative = Field(description="Coupling stiffness K, N/m.")
    damping: _NonNegative = Field(description="Coupling damping B, N s/m.")


class PassivityControllerConfig(BaseModel):
    """Time-domain passivity observer/controller (Hannaford and Ryu 2002) on the VE port."""

    model_config = _FROZEN

    stage: Literal["passivity_controller"] = Field(
        "passivity_controller", description="Stage kind.")
    enabled: bool = Field(
        True, description="false: observe only (the energy is still reported) and never "
                          "correct the force, so a factor can switch the controller off.")
    observe: Literal["device", "coupling"] = Field(
        "device", description="'device': the one-port between the virtual environment and the "
                              "device, energy T sum -f(k) . v_h(k) (Hannaford and Ryu 2002); "
                              "'coupling': the two-port of the virtual coupling between handle "
                              "and object, energy = exact work of the held forces over the "
                              "measured displacements of both ends, damping on their relative "
                              "velocity (catches the energy a sampled coupling generates inside "
                              "the virtual environment).")
    mode: Literal["port", "per_axis"] = Field(
        "port", description="'port': one observer of the port's power f . v (the passivity of "
                            "the 3-D port); 'per_axis': one observer per world axis (stricter: "
                            "also stops energy moved from one axis into another).")
    velocity_floor: _Positive = Field(
        1e-3, description="Smallest speed used in alpha = -E / (T v^2), m/s (avoids the division "
                          "blow-up near rest).")
    max_damping: _Positive = Field(
        100.0, description="Largest damping alpha the controller adds, N s/m: the damping the "
                           "device can render stably (estimate; set it per device).")
    window_s: _Positive | None = Field(
        None, description="Observe only the energy of the last window_s seconds, s; null: since "
                          "the reset.")
    forgetting_time_s: _Positive | None = Field(
        None, description="Time constant with which stored (positive) energy is forgotten, s; "
                          "null: kept.")

    @model_validator(mode="after")
    def _one_memory(self) -> PassivityControllerConfig:
        if self.window_s is not None and self.forgetting_time_s is not None:
            raise ValueError("give window_s or forgetting_time_s, not both")
        return self


class LowPassConfig(BaseModel):
    """First-order low-pass on the command accumulated so far."""

    model_config = _FROZEN

    stage: Literal["low_pass"] = Field("low_pass", description="Stage kind.")
    cutoff_hz: _Positive = Field(description="Cut-off frequency f_c, Hz.")


StageConfig = Annotated[
    (GravityCompensationConfig | ModelBasedCompensationConfig | PDCouplingConfig
     | DamperCouplingConfig | SpringDamperCouplingConfig | PassivityControllerConfig
     | LowPassConfig),
    Field(discriminator="stage"),
]
"""Any stage configuration, told apart by its ``stage`` key."""


class ControllerChainConfig(ControllerConfig):
    """The controller block of a protocol: its rate and velocity estimate (as a 1-DOF device's
    controller, :class:`~study.sim.controller.ControllerConfig`) and its stages."""

    velocity_filter_hz: _Positive = Field(
        100.0, description="Cut-off of the low-pass on differentiated encoder angles, Hz (used "
                           "by the device's velocity estimate).")
    chain: tuple[StageConfig, ...] = Field((), description="Stages, run in this order each "
                                                           "tick.")

    @model_validator(mode="after")
    def _one_passivity_controller(self) -> ControllerChainConfig:
        if sum(isinstance(s, PassivityControllerConfig) for s in self.chain) > 1:
            raise ValueError("a chain has at most one passivity_controller")
        return self


# -- batches ---------------------------------------------------------------------------------


def _as_batch(configs: Any) -> tuple[list[Any], bool]:
    """``(configs as a list, single?)``: one configuration is a batch of one whose arrays the
    caller sees without the batch axis."""
    if isinstance(configs, BaseModel):
        return [configs], True
    configs = list(configs)
    if not configs:
        raise ValueError("a batch needs at least one configuration")
    return configs, False


_SHAPING_FIELDS = {"model_based_compensation": ("space",),
                   "passivity_controller": ("observe", "mode", "window_s")}
"""Fields that shape a stage's computation: a batch's trials must agree on them."""


def _same(configs: list[Any], *fields: str) -> None:
    """Require the fields that shape a stage's computation to agree across a batch."""
    for name in fields:
        values = {repr(getattr(c, name)) for c in configs}
        if len(values) > 1:
            raise ValueError(f"{configs[0].stage}: a batch of trials needs the same {name} in "
                             f"every trial, found {sorted(values)}")


def _column(values: Any) -> np.ndarray:
    """Per-trial parameters as an (N, 1) column that broadcasts over a trial's axes."""
    return np.asarray(values, dtype=float).reshape(-1, 1)


def _rows(values: Any, n: int) -> np.ndarray:
    """An (N, n) float array from one vector (N = 1) or a batch of them."""
    return np.asarray(values, dtype=float).reshape(-1, n)


def _trial_rows(values: Any, trials: int) -> np.ndarray:
    """Vectors (one for every trial, or one per trial) as a (trials, 3) array (a read-only
    broadcast view); other shapes are refused."""
    return np.broadcast_to(_rows(values, 3), (trials, 3))


class _Batched:
    """Common shape handling: arrays are (N, ...) inside; a stage built from one configuration
    (``single``) takes and returns them without the batch axis."""

    _single: bool

    def _view(self, values: np.ndarray) -> np.ndarray:
        return values[0] if self._single else values


# -- the per-tick workspace ------------------------------------------------------------------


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
        Force of the chain's :class:`HandleGuide` on the handle (zero without one).
    """

    def __init__(self, w: _Tick, single: bool) -> None:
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


class _Tick:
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

    def rnea(self, pool: pin.ModelPool, theta: np.ndarray, theta_d: np.ndarray,
             theta_dd: np.ndarray) -> np.ndarray:
        """Inverse dynamics of every trial, ``(N, nv)`` (Pinocchio's batches are columns)."""
        pin.rneaInParallel(1, pool, theta.T, theta_d.T, theta_dd.T, self.out.T)
        return self.out


# -- stages ---------------------------------------------------------------------------------


# -- the stages' arithmetic, trial by trial (compiled: a tick's numpy calls would cost more than
# their arithmetic on a few trials) ---------------------------------------------------------

_DAMPING_SPACES = ("joint", "cartesian", "joint_at_handle")


@kernel
def _add_torque(values, gain, tau, part):
    """``gain values`` (per trial) into the command's torques and into one of their parts."""
    for i in range(values.shape[0]):
        for c in range(values.shape[1]):
            t = values[i, c] * gain[i]
            tau[i, c] += t
            part[i, c] += t


@kernel
def _estimate_acceleration(qd, previous, acc, keep, scale, primed):
    """The filtered backward difference of the velocity estimates (once two ticks were seen):
    ``acc = keep acc + scale (qd - previous)``; ``previous`` becomes ``qd``."""
    for i in range(qd.shape[0]):
        for c in range(qd.shape[1]):
            if primed:
                acc[i, c] = acc[i, c] * keep[i] + (qd[i, c] - previous[i, c]) * scale[i]
            previous[i, c] = qd[i, c]


@kernel
def _add_damping(space, jac, mu, qd, v_h, tau, part):
    """Viscous-friction compensation torques (Eq. 4's ``mu`` term) into the command and its
    damping part: ``mu_i qd_i`` (``joint``), ``J^T (mu * v_h)`` (``cartesian``) or
    ``mu_i |J_i|^2 qd_i`` (``joint_at_handle``, ``J_i`` the handle Jacobian's column i); ``space``
    indexes :data:`_DAMPING_SPACES`."""
    for i in range(jac.shape[0]):
        for c in range(jac.shape[2]):
            if space == 0:
                t = mu[i, c] * qd[i, c]
            elif space == 1:
                t = 0.0
                for r in range(3):
                    t += jac[i, r, c] * (mu[i, r] * v_h[i, r])
            else:
                column = 0.0
                for r in range(3):
                    column += jac[i, r, c] * jac[i, r, c]
                t = column * mu[i, c] * qd[i, c]
            tau[i, c] += t
            part[i, c] += t


@kernel
def _add_coupling(x_h, v_h, x_o, v_o, k, b, f, part):
    """The couplings' force on the handle, ``K (x_o - x_h) + B (v_o - v_h)``, into the port force
    and its coupling part."""
    for i in range(x_h.shape[0]):
        for r in range(3):
            fc = (v_o[i, r] - v_h[i, r]) * b[i] + (x_o[i, r] - x_h[i, r]) * k[i]
            f[i, r] += fc
            part[i, r] += fc


@kernel
def _low_pass(u, y, a):
    """One tick of first-order low-passes: ``y = a y + (1 - a) u = a (y - u) + u``, written into
    ``y`` and ``u``."""
    for i in range(u.shape[0]):
        for c in range(u.shape[1]):
            value = (y[i, c] - u[i, c]) * a[i] + u[i, c]
            y[i, c] = value
            u[i, c] = value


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


class GravityCompensation(_Batched):
    """``tau = gain g(q)`` from the device model, at the measured angles.

    Parameters
    ----------
    configs : GravityCompensationConfig or sequence of them
        Stage parameters, one per trial of the batch.
    model : object
        The chain's model workspace.
    """

    def __init__(self, configs: Any, model: _Model) -> None:
        configs, self._single = _as_batch(configs)
        self.config = configs[0]
        self._m = model
        self._gain = np.array([c.gain for c in configs], dtype=float)

    def reset(self) -> None:
        """No state."""

    def apply(self, w: _Tick) -> None:
        """Add the gravity torques of this tick to the command (``rnea(q, 0, 0) = g(q)``)."""
        m = self._m
        g = m.rnea(m.pool, w.theta, m.zero, m.zero)
        if not m.identity:
            g = g @ m.s
        _add_torque(g, self._gain, w.tau, w.tau_gravity)


class ModelBasedCompensation(_Batched):
    """Compensation of the arm's inertia and viscous friction, 004 Eq. 4.

    ``tau = inertia_gain M(q) qdd_hat + C(q, qd) qd + friction term``, the friction term
    according to ``space`` (see the module docstring); ``M`` includes the rotor armature.
    ``qdd_hat`` is the backward difference of successive velocity estimates through a first-order
    low-pass, ``qdd_hat += a ((qd(n) - qd(n-1)) / T - qdd_hat)`` with ``a = 1 - exp(-2 pi f_a
    T)``; it is zero until two ticks were seen and lags the true acceleration by about
    ``1 / (2 pi f_a)`` plus the velocity filter's lag. Through that lag the compensated arm
    keeps its inertia at high frequency and loses the fraction ``inertia_gain`` of it at low
    frequency (all of it with the default 1, as Eq. 4 is written).

    Parameters
    ----------
    configs : ModelBasedCompensationConfig or sequence of them
        Stage parameters, one per trial of the batch (the same ``space``).
    model : object
        The chain's model workspace.
    period_s : float
        Controller period T, s.
    """

    def __init__(self, configs: Any, model: _Model, period_s: float) -> None:
        configs, self._single = _as_batch(configs)
        _same(configs, *_SHAPING_FIELDS["model_based_compensation"])
        config = self.config = configs[0]
        n = model.n
        size = 3 if config.space == "cartesian" else n
        for c in configs:
            if len(c.mu) != size:
                axes = "world axes x, y, z" if config.space == "cartesian" else "device joints"
                raise ValueError(f"model_based_compensation: mu has {len(c.mu)} values for "
                                 f"{size} {axes} (space {config.space!r})")
        self._m = model
        self._mu = np.array([c.mu for c in configs], dtype=float)
        self._damping = bool(self._mu.any())
        self._gain = _column([c.inertia_gain for c in configs])
        self._unit_gain = bool(np.all(self._gain == 1.0))
        self._coriolis = _column([c.coriolis for c in configs])
        self._all_coriolis = bool(np.all(self._coriolis == 1.0))
        self._inertial = bool(np.any(self._gain > 0.0) or np.any(self._coriolis > 0.0))
        alpha = -np.expm1(-2.0 * math.pi * _column([c.acceleration_filter_hz for c in configs])
                          * period_s)
        self._keep = (1.0 - alpha)[:, 0]
        self._scale = (alpha / period_s)[:, 0]
        self._ones = np.ones(len(configs))
        self._space_code = _DAMPING_SPACES.index(config.space)
        trials = len(configs)
        self._acc = np.zeros((trials, n))
        self._previous = np.zeros((trials, n))
        self._primed = False

    @property
    def acceleration(self) -> np.ndarray:
        """Filtered acceleration estimate ``qdd_hat``, rad/s^2 (a copy)."""
        return self._view(self._acc).copy()

    def reset(self) -> None:
        """Forget the acceleration estimate."""
        self._acc.fill(0.0)
        self._primed = False

    def apply(self, w: _Tick) -> None:
        """Add this tick's compensation torques to the command."""
        qd, acc = w.qd, self._acc
        _estimate_acceleration(qd, self._previous, acc, self._keep, self._scale, self._primed)
        self._primed = True
        if self._inertial:
            m = self._m
            a = acc if self._unit_gain else acc * self._gain
            v = w.theta_d if self._all_coriolis else w.theta_d * self._coriolis
            if m.identity:
                t = m.rnea(m.kinetic_pool, w.theta, v, a)
            else:
                t = m.rnea(m.kinetic_pool, w.theta, v, a @ m.s.T) @ m.s
            _add_torque(t, self._ones, w.tau, w.tau_inertia)
        if self._damping:
            _add_damping(self._space_code, w.jac, self._mu, qd, w.v_h, w.tau, w.tau_damping)


class _Coupling(_Batched):
    """Spring and damper between the handle and the object: ``f_h = K dx + B dv``."""

    def __init__(self, configs: list[Any], single: bool, stiffness: Any, damping: Any) -> None:
        self._single = single
        self.config = configs[0]
        self._k = np.asarray(stiffness, dtype=float).reshape(-1)
        self._b = np.asarray(damping, dtype=float).reshape(-1)

    @property
    def stiffness(self) -> Any:
        """Coupling stiffness K, N/m (one per trial in a batch)."""
        return float(self._k[0]) if self._single else self._k

    @property
    def damping(self) -> Any:
        """Coupling damping B, N s/m (one per trial in a batch)."""
        return float(self._b[0]) if self._single else self._b

    def reset(self) -> None:
        """No state."""

    def force(self, x_h: Any, v_h: Any, x_o: Any, v_o: Any) -> np.ndarray:
        """Force on the handle, ``K (x_o - x_h) + B (v_o - v_h)``, N; the object receives its
        opposite."""
        trials = self._k.shape[0]
        force = np.zeros((trials, 3))
        _add_coupling(*(_trial_rows(a, trials) for a in (x_h, v_h, x_o, v_o)), self._k,
                      self._b, force, np.zeros((trials, 3)))
        return self._view(force)

    def apply(self, w: _Tick) -> None:
        """Add the coupling force to the port."""
        if not w.has_object:
            raise ValueError(f"{type(self).__name__} needs the virtual object's position and "
                             "velocity")
        _add_coupling(w.x_h, w.v_h, w.x_o, w.v_o, self._k, self._b, w.f,
                      w.force_coupling)


class PDCoupling(_Coupling):
    """PD coupling with gains normalised by the object mass: ``K = m w^2``, ``B = 2 zeta m w``.

    Parameters
    ----------
    configs : PDCouplingConfig or sequence of them
        Stage parameters, one per trial of the batch.
    object_mass_kg : float, sequence of float, or None
        Mass of the virtual object (per trial, or one for all), kg, used when a configuration's
        ``mass_kg`` is null.
    """

    def __init__(self, configs: Any, object_mass_kg: Any = None) -> None:
        configs, single = _as_batch(configs)
        masses = np.broadcast_to(np.asarray(
            np.nan if object_mass_kg is None else object_mass_kg, dtype=float), len(configs))
        mass = np.array([c.mass_kg if c.mass_kg is not None else m
                         for c, m in zip(configs, masses)], dtype=float)
        if not np.all(mass > 0):
            raise ValueError("pd_coupling normalises its gains by the object mass: give mass_kg "
                             "or the environment's object mass")
        w = 2.0 * math.pi * np.array([c.natural_frequency_hz for c in configs])
        zeta = np.array([c.damping_ratio for c in configs])
        super().__init__(configs, single, mass * w * w, 2.0 * zeta * mass * w)
        self._mass = mass

    @property
    def mass_kg(self) -> Any:
        """Mass the gains are normalised by, kg."""
        return float(self._mass[0]) if self._single else self._mass


class DamperCoupling(_Coupling):
    """Pure damper ``f_h = B (v_o - v_h)``.

    Parameters
    ----------
    configs : DamperCouplingConfig or sequence of them
        Stage parameters, one per trial of the batch.
    """

    def __init__(self, configs: Any) -> None:
        configs, single = _as_batch(configs)
        super().__init__(configs, single, [0.0] * len(configs), [c.damping for c in configs])


class SpringDamperCoupling(_Coupling):
    """Spring and damper ``f_h = K (x_o - x_h) + B (v_o - v_h)`` with absolute gains.

    Parameters
    ----------
    configs : SpringDamperCouplingConfig or sequence of them
        Stage parameters, one per trial of the batch.
    """

    def __init__(self, configs: Any) -> None:
        configs, single = _as_batch(configs)
        super().__init__(configs, single, [c.stiffness for c in configs],
                         [c.damping for c in configs])


class PassivityController(_Batched):
    """Time-domain passivity observer and controller (Hannaford and Ryu 2002).

    Sign convention. ``f`` is the force the port applies to the handle and ``v`` the port
    velocity; the power flowing into the virtual environment is ``-f . v``. A passive environment
    keeps the observed energy ``E >= 0``.

    Ports (``observe``).

    * ``device``: the one-port between the virtual environment and the device, ``v = v_h`` the
      handle velocity. The observer holds ``E(n) = T sum_k -f(k) . v(k)`` over the forces actually
      delivered (after any later stage and saturation, see :meth:`commit`); they include the
      controller's own damping, so the energy it dissipated is in ``E``. This pairs the force of
      a tick with the velocity measured at its start, as Hannaford and Ryu do.
    * ``coupling``: the two-port of the virtual coupling, handle on one side and virtual object
      on the other, ``v = v_h - v_o``. A sampled coupling generates energy inside the virtual
      environment, between its two ends: its spring force is held over the tick that follows
      the sample, so over one tick it takes in ``K r(k) (r(k+1) - r(k)) = 1/2 K (r(k+1)^2 -
      r(k)^2) - 1/2 K (r(k+1) - r(k))^2`` (``r`` its stretch) and gives back ``1/2 K dr^2`` more
      than a spring (Colgate's ``K T / 2``). A device-side observer cannot see that energy when
      the light object carries it (the handle hardly moves), and the pairing ``f(k) v(k)``,
      with ``v(k)`` the backward difference, books ``+1/2 K dr^2`` instead: it hides exactly the
      generated energy. This observer books, at each tick, the exact work the forces held over
      the previous tick did on both ends, ``-(f_h . dx_h + f_o . dx_o)``, from the measured
      displacements (encoder angles for the handle, the simulation for the object) and the
      forces delivered (the handle's after any later stage and saturation, see :meth:`hold`).
      Its damping ``-alpha (v_h - v_o)`` acts on the handle and, opposite, on the object: a
      damper inside the coupling. The observer starts with the energy the coupling's springs
      hold at its first sample, ``1/2 K |x_o - x_h|^2`` (``K`` the couplings' total stiffness):
      a coupling that starts stretched (holding the object's weight) may give it back.
      Encoder quantisation biases this observer: each count the handle moves books about
      ``1/2 K q^2`` (``q`` one count at the handle) as generated, because the force changes one
      tick after the count does (about 10 mJ over a transfer of the friction task with the
      mass-normalised 10 Hz coupling and the Virtuose's 55 um counts), and the controller, which
      knows the springs' storage (below), acts on it: on 004's chain (that coupling, a 100 Hz
      low-pass after the controller) it adds up to 12 N during 1.5 s of a 1.8 s transfer. A
      ``window_s`` or ``forgetting_time_s`` memory does not remove it (they forget stored energy,
      not deficits). Use this port where the coupling is not passive by design (stiff, lightly
      damped), the device's port for a coupling that is.

    Controller (impedance causality). Each tick, with the environment's force ``f_ve(n)``, the
    port would hold ``W = E + T (-f_ve . v)`` (the energy of the tick to come, predicted from
    the velocities). If ``W < 0`` the controller adds the damping
    ``alpha = min(-W / (T max(|v|^2, v_floor^2)), max_damping)`` and the port renders
    ``f = f_ve - alpha v``, which brings ``W`` back to zero unless the floor or the cap bind; what
    remains is carried to the next tick. In ``per_axis`` mode each world axis has its own
    observer and damping (``v_i`` and ``f_i``), a stricter condition than the port's. On the
    coupling's port the storage function is known (the couplings' springs, ``1/2 K |r|^2``), and
    the controller keeps the energy the coupling dissipated, not merely the energy it took in,
    from going negative: ``W = E - 1/2 K |r - T v|^2 + T (-f_ve . v)``, the energy taken in less
    what the springs will hold after the tick (``r`` changes at ``-v``). For a spring ``K`` and
    damper ``B`` this is ``W = D + T (B - K T / 2) |v|^2`` with ``D`` the dissipated energy so
    far: the controller supplies the damping Colgate's bound asks for, tick by tick, as soon as
    the coupling's own falls short (with ``E >= 0`` alone it would wait until the generated
    energy exceeded what the springs store, then act in bursts).

    Memory. Energy stored by a passive element (a damped coupling absorbs energy all the time)
    hides later activity until it is spent. ``window_s`` observes only the last ``window_s``
    seconds (a running sum over a ring buffer); ``forgetting_time_s`` lets a positive ``E`` decay
    with that time constant (a deficit is never forgotten).

    Parameters
    ----------
    configs : PassivityControllerConfig or sequence of them
        Stage parameters, one per trial of the batch (the same ``observe``, ``mode`` and
        ``window_s``).
    period_s : float
        Controller period T, s.
    coupling_stiffness : float or sequence of float
        Total stiffness (per trial, or one for all) of the couplings the ``coupling`` observer
        watches, N/m (for the energy they hold at the start).

    Attributes
    ----------
    observes_coupling : bool
        Whether the observer is on the coupling's two-port (``observe: coupling``).
    """

    def __init__(self, configs: Any, period_s: float, coupling_stiffness: Any = 0.0) -> None:
        configs, self._single = _as_batch(configs)
        _same(configs, *_SHAPING_FIELDS["passivity_controller"])
        config = self.config = configs[0]
        trials = len(configs)
        self._stiffness = np.broadcast_to(np.asarray(coupling_stiffness, float), trials).copy()
        self._period = float(period_s)
        self._per_axis = config.mode == "per_axis"
        self._enabled = np.array([c.enabled for c in configs], dtype=bool)
        self._any_enabled = bool(self._enabled.any())
        self.observes_coupling = config.observe == "coupling"
        self._k = k = 3 if self._per_axis else 1
        self._floor2 = np.array([c.velocity_floor for c in configs], dtype=float) ** 2
        self._cap = np.array([c.max_damping for c in configs], dtype=float)
        tau = np.array([math.inf if c.forgetting_time_s is None else c.forgetting_time_s
                        for c in configs])
        # (the kernels read an empty array as "none")
        self._forget = np.exp(-period_s / tau) if np.isfinite(tau).any() else np.zeros(0)
        window = max(1, round(config.window_s / period_s)) if config.window_s is not None else 0
        self._ring = np.zeros((window, trials, k))
        self._e = np.zeros((trials, k))
        self._w = np.zeros((trials, k))  # the energy after the coming tick, before correction
        self._alpha = np.zeros((trials, k))
        self._storage = np.zeros((trials, k))  # coupling port: the springs' energy after the tick
        self._head = 0
        # one value per trial: the energy held (summed over the axes) and the largest damping
        self.energy_total = np.zeros(trials) if self._per_axis else self._e[:, 0]
        """Observed energy of each trial after the last tick, J (summed over the axes)."""
        self.alpha_largest = np.zeros(trials) if self._per_axis else self._alpha[:, 0]
        """Damping added to each trial by the last correction, N s/m (its largest axis)."""
        # coupling port: forces held over the last tick and the positions at its start
        self._held = np.zeros((4, trials, 3))
        self._no_velocity = np.zeros((trials, 3))  # the port velocity's other end, device port
        self._holding = False
        self._started = False

    @property
    def energy(self) -> np.ndarray:
        """Observed energy E, J: one value for the port, or one per world axis."""
        return self._view(self._e).copy()

    @property
    def alpha(self) -> np.ndarray:
        """Damping added by the last correction, N s/m (one value, or one per world axis)."""
        return self._view(self._alpha).copy()

    def reset(self) -> None:
        """Empty the observer."""
        self._e.fill(0.0)
        self._alpha.fill(0.0)
        self._storage.fill(0.0)
        self._ring.fill(0.0)
        self._head = 0
        self._holding = False
        self._started = False

    def _correct(self, f: np.ndarray, v_h: np.ndarray, v_o: np.ndarray, f_out: np.ndarray,
                 force_passivity: np.ndarray) -> bool:
        """Set ``alpha`` for the port force ``f`` (port velocity ``v = v_h - v_o``) and, when a
        trial needs it, add the correction ``-alpha v`` to ``f_out`` and write it into
        ``force_passivity``; False when no trial needs one (``alpha`` is then zero)."""
        return _passivity_correct(f, v_h, v_o, self._e, self._storage, self._ring, self._head,
                                  self._period, self._per_axis, self._enabled, self._floor2,
                                  self._cap, self._w, self._alpha, f_out, force_passivity)

    def control(self, force: Any, velocity: Any) -> np.ndarray:
        """Force to render at the port this tick (the observer is not updated: see
        :meth:`commit` and :meth:`hold`).

        Parameters
        ----------
        force : array_like
            Force of the virtual environment on the handle, N (3 values, or N x 3).
        velocity : array_like
            Port velocity, m/s (3 values, or N x 3): ``v_h``, or ``v_h - v_o`` on the coupling's
            port.

        Returns
        -------
        numpy.ndarray
            ``force - alpha v``, N.
        """
        trials = self._e.shape[0]
        f = _trial_rows(force, trials)
        out = f.copy()
        if self._any_enabled:
            self._correct(f, _trial_rows(velocity, trials), self._no_velocity, out,
                          np.zeros((trials, 3)))
        return self._view(out)

    def commit(self, force: Any, velocity: Any) -> None:
        """Book the energy ``-T f . v`` of the force actually delivered this tick (device port).

        Parameters
        ----------
        force : array_like
            Port force on the handle as delivered (after later stages and saturation), N.
        velocity : array_like
            Handle velocity of the tick, m/s.
        """
        trials = self._e.shape[0]
        self._commit(_trial_rows(force, trials), _trial_rows(velocity, trials))

    def _commit(self, f: np.ndarray, v: np.ndarray) -> None:
        self._head = _passivity_commit(f, v, self._period, self._per_axis, self._e, self._ring,
                                       self._head, self._forget)

    def hold(self, force_handle: Any, force_object: Any, handle_position: Any,
             object_position: Any) -> None:
        """Remember the coupling forces delivered this tick and where both ends are at its start
        (coupling port); :meth:`observe` books their work at the next tick.

        Parameters
        ----------
        force_handle, force_object : array_like
            Forces delivered to the handle (after later stages and saturation) and to the
            object, N, world axes.
        handle_position, object_position : array_like
            Measured positions of the handle and of the object's grasp point, m.
        """
        trials = self._e.shape[0]
        _passivity_hold(self._held, *(_trial_rows(a, trials) for a in (
            force_handle, force_object, handle_position, object_position)))
        self._holding = True

    def observe(self, handle_position: Any, object_position: Any) -> None:
        """Book the work the forces of the last :meth:`hold` did over the displacements since
        (coupling port): ``-(f_h . (x_h - x_h0) + f_o . (x_o - x_o0))``, J. The first call
        after a reset books the energy the couplings' springs hold."""
        trials = self._e.shape[0]
        self._observe(_trial_rows(handle_position, trials), _trial_rows(object_position, trials))

    def _observe(self, x_h: np.ndarray, x_o: np.ndarray) -> None:
        self._head = _passivity_observe(x_h, x_o, self._held, self._stiffness, not self._started,
                                        self._holding, self._per_axis, self._e, self._ring,
                                        self._head, self._forget)
        self._started = True
        self._holding = False

    def apply(self, w: _Tick) -> None:
        """Book the last tick's work (coupling port) and add the controller's damping force to
        the port force."""
        if self.observes_coupling:
            if not w.has_object:
                raise ValueError("passivity_controller with observe: coupling needs the virtual "
                                 "object's state")
            self._observe(w.x_h, w.x_o)
            v_o = w.v_o
            _passivity_storage(w.x_h, w.x_o, w.v_h, v_o, self._period, self._stiffness,
                               self._per_axis, self._storage)
        else:
            v_o = self._no_velocity
        # (a chain has one passivity controller: force_passivity, zero at the tick's start, is
        # its own)
        if self._any_enabled:
            self._correct(w.f, w.v_h, v_o, w.f, w.force_passivity)

    def deliver(self, w: _Tick) -> None:
        """Book (device port) or hold (coupling port) the forces delivered this tick."""
        if self.observes_coupling:
            self.hold(w.f, w.force_object, w.x_h, w.x_o)
        else:
            self._commit(w.f, w.v_h)
        if self._per_axis:  # (on the port, the totals are views of the observer's arrays)
            _passivity_totals(self._e, self._alpha, self.energy_total, self.alpha_largest)


@kernel
def _passivity_book(e, i, j, sample, ring, head, forget):
    """Add one tick's energy ``sample`` to observer ``e[i, j]``, through the window (``ring``,
    its slot ``head``) or the forgetting (``forget``, per trial); empty arrays: neither."""
    if ring.shape[0]:
        e[i, j] -= ring[head, i, j]
        ring[head, i, j] = sample
    e[i, j] += sample
    if forget.shape[0] and e[i, j] > 0.0:
        e[i, j] *= forget[i]


@kernel
def _passivity_commit(f, v, period, per_axis, e, ring, head, forget):
    """Book ``-T f . v`` (per axis: ``-T f_i v_i``) of the delivered force; returns the window's
    next slot."""
    for i in range(f.shape[0]):
        if per_axis:
            for j in range(3):
                _passivity_book(e, i, j, f[i, j] * v[i, j] * -period, ring, head, forget)
        else:
            power = f[i, 0] * v[i, 0] + f[i, 1] * v[i, 1] + f[i, 2] * v[i, 2]
            _passivity_book(e, i, 0, -period * power, ring, head, forget)
    return (head + 1) % ring.shape[0] if ring.shape[0] else 0


@kernel
def _passivity_observe(x_h, x_o, held, stiffness, start, holding, per_axis, e, ring, head,
                       forget):
    """Coupling port: at the ``start``, book the energy the couplings' springs hold,
    ``1/2 K |x_o - x_h|^2``; if ``holding``, book the work of the forces held over the last
    tick, ``-(f_h . (x_h - x_h0) + f_o . (x_o - x_o0))``. Returns the window's next slot."""
    slots = ring.shape[0]
    if start:
        for i in range(x_h.shape[0]):
            total = 0.0
            for j in range(3):
                r = x_o[i, j] - x_h[i, j]
                value = 0.5 * stiffness[i] * (r * r)
                if per_axis:
                    _passivity_book(e, i, j, value, ring, head, forget)
                else:
                    total += value
            if not per_axis:
                _passivity_book(e, i, 0, total, ring, head, forget)
        head = (head + 1) % slots if slots else 0
    if holding:
        for i in range(x_h.shape[0]):
            total = 0.0
            for j in range(3):
                work = (held[0, i, j] * (x_h[i, j] - held[2, i, j])
                        + held[1, i, j] * (x_o[i, j] - held[3, i, j]))
                if per_axis:
                    _passivity_book(e, i, j, -work, ring, head, forget)
                else:
                    total += work
            if not per_axis:
                _passivity_book(e, i, 0, -total, ring, head, forget)
        head = (head + 1) % slots if slots else 0
    return head


@kernel
def _passivity_storage(x_h, x_o, v_h, v_o, period, stiffness, per_axis, storage):
    """Energy the couplings' springs will hold after the coming tick, ``1/2 K |r - T v|^2``
    with ``r = x_o - x_h`` and ``v = v_h - v_o``, J (per axis, or summed)."""
    for i in range(x_h.shape[0]):
        total = 0.0
        for j in range(3):
            r = x_o[i, j] - x_h[i, j] - period * (v_h[i, j] - v_o[i, j])
            if per_axis:
                storage[i, j] = r * r * (0.5 * stiffness[i])
            else:
                total += r * r
        if not per_axis:
            storage[i, 0] = total * (0.5 * stiffness[i])


@kernel
def _passivity_correct(f, v_h, v_o, e, storage, ring, head, period, per_axis, enabled, floor2,
                       cap, w, alpha, f_out, force_passivity):
    """The controller's damping for the tick (:class:`PassivityController`): the energy ``w``
    the port would hold after it, ``E - storage - T f . v`` (less the window's oldest slot), and
    where it is negative in an enabled trial ``alpha = min(-w / (T max(|v|^2, v_floor^2)),
    cap)``; the damping force ``-alpha v`` is added to ``f_out`` and written into
    ``force_passivity``. Returns whether any trial needed it (else ``alpha`` is zero and the
    outputs untouched)."""
    trials, k = w.shape
    short = False
    for i in range(trials):
        for j in range(k):
            if per_axis:
                power = f[i, j] * (v_h[i, j] - v_o[i, j])
            else:
                power = 0.0
                for r in range(3):
                    power += f[i, r] * (v_h[i, r] - v_o[i, r])
            value = e[i, j] - storage[i, j]
            value -= period * power
            if ring.shape[0]:
                value -= ring[head, i, j]
            w[i, j] = value
            short = short or (value < 0.0 and enabled[i])
    if not short:
        alpha[...] = 0.0
        return False
    for i in range(trials):
        for j in range(k):
            if per_axis:
                v = v_h[i, j] - v_o[i, j]
                v2 = v * v
            else:
                v2 = 0.0
                for r in range(3):
                    v = v_h[i, r] - v_o[i, r]
                    v2 += v * v
            a = np.minimum(-w[i, j] / (period * np.maximum(v2, floor2[i])), cap[i])
            alpha[i, j] = a if w[i, j] < 0.0 and enabled[i] else 0.0
        for r in range(3):
            damping = -(alpha[i, r if per_axis else 0] * (v_h[i, r] - v_o[i, r]))
            f_out[i, r] += damping
            force_passivity[i, r] = damping
    return True


@kernel
def _passivity_hold(held, force_handle, force_object, handle_position, object_position):
    """Coupling port: remember the tick's delivered forces and where both ends are."""
    for i in range(force_handle.shape[0]):
        for j in range(3):
            held[0, i, j] = force_handle[i, j]
            held[1, i, j] = force_object[i, j]
            held[2, i, j] = handle_position[i, j]
            held[3, i, j] = object_position[i, j]


@kernel
def _passivity_totals(e, alpha, energy_total, alpha_largest):
    """Per-axis observers' energy summed over the axes and their largest damping, per trial."""
    for i in range(e.shape[0]):
        energy_total[i] = e[i, 0] + e[i, 1] + e[i, 2]
        alpha_largest[i] = np.maximum(np.maximum(alpha[i, 0], alpha[i, 1]), alpha[i, 2])


class LowPass(_Batched):
    """First-order low-pass with exact discretisation, ``a = exp(-2 pi f_c T)``.

    ``y(n) = a y(n-1) + (1 - a) u(n)``: the continuous filter ``1 / (1 + s / (2 pi f_c))``
    sampled with the input held over the period that ends at the sample, so a unit step applied
    at tick 0 gives ``y(n) = 1 - exp(-(n + 1) T / tau)``, ``tau = 1 / (2 pi f_c)``. In a chain it
    filters the joint torques and the port force accumulated so far (each with its own state:
    the port force stays Cartesian, and the passivity observer books what is delivered). The
    state starts at zero.

    Parameters
    ----------
    configs : LowPassConfig or sequence of them
        Stage parameters, one per trial of the batch.
    period_s : float
        Controller period T, s.
    size : int
        Number of filtered channels.
    """

    def __init__(self, configs: Any, period_s: float, size: int) -> None:
        configs, self._single = _as_batch(configs)
        self.config = configs[0]
        self._a = np.exp(-2.0 * math.pi * np.array([c.cutoff_hz for c in configs], dtype=float)
                         * period_s)
        self._y = np.zeros((len(configs), size))

    @property
    def a(self) -> Any:
        """Pole of the discrete filter (one per trial in a batch)."""
        return float(self._a[0]) if self._single else self._a

    @property
    def state(self) -> np.ndarray:
        """Filter output of the last tick."""
        return self._view(self._y).copy()

    def reset(self) -> None:
        """Set the filter state to zero."""
        self._y.fill(0.0)

    def filter(self, u: Any) -> np.ndarray:
        """Advance one tick with input ``u`` (all channels) and return the output."""
        values = _rows(u, self._y.shape[1]).copy()
        _low_pass(values, self._y, self._a)
        return self._view(values)

    def apply(self, w: _Tick) -> None:
        """Filter the joint torques and the port force accumulated so far, in place (the
        channels are the joints, then the port force's three axes)."""
        _low_pass(w.command, self._y, self._a)


class HandleGuide:
    """A virtual guide on the handle: a spring and damper along ``normal`` about the plane
    ``normal . x = offset``, on the measured handle state,
    ``f = -(K (normal . x_h - offset) + B normal . v_h) normal``.

    A task whose motion lies in a plane holds the handle in it with this (the friction task's
    scene is a vertical plane; 004's participants kept their motion in it themselves).

    Parameters
    ----------
    normal : array_like
        Unit normal of the plane, world axes (3 values).
    offset : float
        Position of the plane along ``normal``, m.
    stiffness : float
        Guide stiffness K, N/m.
    damping : float
        Guide damping B, N s/m.
    """

    def __init__(self, normal: Any, offset: float, stiffness: float, damping: float) -> None:
        self.normal = np.asarray(normal, dtype=float).reshape(3)
        self.offset = float(offset)
        self.stiffness = float(stiffness)
        self.damping = float(damping)
        self.terms = np.concatenate((-self.stiffness * self.normal, -self.damping * self.normal,
                                     [-self.stiffness * self.offset], self.normal))
        """``-K n, -B n, -K offset, n`` (10 values): the guide as the chain's command kernel
        evaluates it."""


# -- the chain ------------------------------------------------------------------------------


def chain_structure(config: ControllerChainConfig) -> tuple:
    """What a batch of trials must share to run in one :class:`ControllerChain`: the rate, the
    velocity filter, the stages in order and the fields that shape a stage's computation (every
    other parameter may differ from trial to trial)."""
    return (config.rate_hz, config.velocity_filter_hz,
            *((s.stage, *(repr(getattr(s, f)) for f in _SHAPING_FIELDS.get(s.stage, ())))
              for s in config.chain))


def _structure_difference(first: ControllerChainConfig, other: ControllerChainConfig) -> str:
    """The first thing that keeps ``other`` out of a batch with ``first``, in words."""
    for name in ("rate_hz", "velocity_filter_hz"):
        if getattr(first, name) != getattr(other, name):
            return f"{name} ({getattr(other, name)} against {getattr(first, name)})"
    stages, others = [s.stage for s in first.chain], [s.stage for s in other.chain]
    if stages != others:
        return f"its stages ({others} against {stages})"
    for i, (a, b) in enumerate(zip(first.chain, other.chain)):
        for name in _SHAPING_FIELDS.get(a.stage, ()):
            if getattr(a, name) != getattr(b, name):
                return (f"chain[{i}] ({a.stage}) {name}: {getattr(b, name)!r} against "
                        f"{getattr(a, name)!r}")
    return "its structure"  # pragma: no cover - chain_structure has no other parts


class ControllerChain:
    """The stages of a :class:`ControllerChainConfig`, run each tick on one arm device or on a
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
    device : study.sim.arm.ArmDevice
        The arm: its Pinocchio model, joint map, handle frame and torque limits are used.
    object_mass_kg : float or sequence of float, optional
        Mass of the virtual object (per trial, or one for all), kg, for couplings normalised by
        it.
    guide : HandleGuide, optional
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
                 guide: HandleGuide | None = None) -> None:
        configs, single = _as_batch(config)
        self._has_guide = guide is not None
        self._guide_terms = guide.terms if guide is not None else np.zeros(10)
        structure = chain_structure(configs[0])
        for trial, other in enumerate(configs[1:], start=2):
            if chain_structure(other) != structure:
                kinds = ", ".join(f for fields in _SHAPING_FIELDS.values() for f in fields)
                raise ValueError("a batch of trials needs the same controller rate, velocity "
                                 f"filter, stages and stage kinds ({kinds}) in every trial; "
                                 f"trial {trial} differs from trial 1 in "
                                 f"{_structure_difference(configs[0], other)}")
        self.config = configs[0]
        self.period_s = self.config.period_s
        self.trials = trials = len(configs)
        self._single = single
        model = _Model(device, trials)
        self._m = model
        n = model.n
        self._w = _Tick(trials, n, model.nv, model.identity)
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
        self.stages: list[Any] = []
        self._passivity: PassivityController | None = None
        self.needs_object = False
        coupling_stiffness = np.zeros(trials)
        for i, first in enumerate(self.config.chain):
            cfgs = [c.chain[i] for c in configs]
            cfg: Any = cfgs[0] if single else cfgs
            stage: Any
            if isinstance(first, GravityCompensationConfig):
                stage = GravityCompensation(cfg, model)
            elif isinstance(first, ModelBasedCompensationConfig):
                stage = ModelBasedCompensation(cfg, model, self.period_s)
            elif isinstance(first, PDCouplingConfig):
                stage = PDCoupling(cfg, object_mass_kg)
            elif isinstance(first, DamperCouplingConfig):
                stage = DamperCoupling(cfg)
            elif isinstance(first, SpringDamperCouplingConfig):
                stage = SpringDamperCoupling(cfg)
            elif isinstance(first, PassivityControllerConfig):
                stage = self._passivity = PassivityController(cfg, self.period_s,
                                                              coupling_stiffness.copy())
                self._w.passivity_energy = stage.energy_total
                self._w.passivity_alpha = stage.alpha_largest
            elif isinstance(first, LowPassConfig):
                stage = LowPass(cfg, self.period_s, n + 3)
            else:  # pragma: no cover - the union admits nothing else
                raise TypeError(f"unknown stage {first!r}")
            if isinstance(stage, _Coupling):
                self.needs_object = True
                coupling_stiffness += stage._k
            self.stages.append(stage)
        self._apply = [stage.apply for stage in self.stages]
        # the passivity controller's damping is inside the coupling: the object feels it too
        self._object_feels_passivity = (self._passivity is not None
                                        and self._passivity.observes_coupling)
        self.coupling_stiffness = coupling_stiffness
        """Total stiffness of the chain's couplings per trial, N/m (N values)."""

    def reset(self) -> None:
        """Reset every stage's state (filters, acceleration estimate, passivity observer)."""
        for stage in self.stages:
            stage.reset()
        self._w.passivity_energy.fill(0.0)
        self._w.passivity_alpha.fill(0.0)

    def compute(self, q: Any, qd: Any, object_position: Any = None,
                object_velocity: Any = None) -> ChainOutput:
        """Run one tick.

        Parameters
        ----------
        q, qd : array_like
            Measured joint angles (rad) and estimated joint velocities (rad/s): one trial's, or
            N x joints for a batch.
        object_position, object_velocity : array_like, optional
            Position (m) and velocity (m/s) of the virtual object's grasp point, world axes (3
            values, or N x 3); required when the chain has a coupling stage.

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
        _begin_tick(jac, w.qd, w.v_h, w.command, w.tau_parts, w.port_parts)
        for apply in self._apply:
            apply(w)

        # Command tau + J^T (f_port + f_guide), saturated joint by joint; the handle forces.
        _command(w.f, w.x_h, w.v_h, self._has_guide, self._guide_terms, w.jac, w.tau,
                 self._limit, w.tau_parts, w.tau_requested, w.saturated, w.p, w.force_parts,
                 w.force_guide, w.force_coupling, w.force_passivity, w.force_object,
                 self._object_feels_passivity, w.scratch)
        pc = self._passivity
        if pc is not None:
            pc.deliver(w)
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

