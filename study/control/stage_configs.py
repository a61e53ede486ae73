"""Configurations of the built-in controller stages: what a protocol writes in ``controller.chain``
(pydantic only, so that a protocol validates without the physics stack)."""

from __future__ import annotations

import math
from typing import Any, ClassVar, Literal

from pydantic import Field, model_validator

from study.control.contract import StageConfig
from study.quantities import Flag, Fraction, KeyProblem, NonNegative, Positive, Real

__all__ = ["GravityCompensationConfig", "ModelBasedCompensationConfig", "PDCouplingConfig",
           "DamperCouplingConfig", "SpringDamperCouplingConfig", "PassivityControllerConfig",
           "LowPassConfig", "OptimalPostureConfig", "AdaptiveCancellationConfig"]





class GravityCompensationConfig(StageConfig):
    """Gravity compensation from the device model: ``tau = gain g(q)``."""

    stage: Literal["gravity_compensation"] = Field(
        "gravity_compensation", description="Stage kind.")
    gain: NonNegative = Field(1.0, description="Fraction of the model's gravity torques "
                                                "compensated (1: all).")


class ModelBasedCompensationConfig(StageConfig):
    """Model-based compensation of inertia and viscous friction (004, Eq. 4)."""

    stage: Literal["model_based_compensation"] = Field(
        "model_based_compensation", description="Stage kind.")
    mu: tuple[NonNegative, ...] = Field(
        (0.0, 0.0, 0.0),
        description="Viscous friction compensated per axis: kg/s (N s/m) along the world axes x, "
                    "y, z of the handle for space 'cartesian' (3 values) and per device joint "
                    "for 'joint_at_handle'; N m s/rad per device joint for 'joint'.")
    space: Literal["cartesian", "joint", "joint_at_handle"] = Field(
        "cartesian",
        description="Axes of mu: 'cartesian' tau = J^T diag(mu) J qd; 'joint' tau_i = mu_i qd_i; "
                    "'joint_at_handle' tau_i = mu_i |J_i|^2 qd_i.")
    inertia_gain: Fraction = Field(
        1.0, description="Fraction of M(q) qdd_hat compensated (1: Eq. 4 as written; 0: none).")
    coriolis: Flag = Field(True, description="Compensate the Coriolis and centrifugal torques "
                                             "C(q, qd) qd of Eq. 4.")
    acceleration_filter_hz: Positive = Field(
        20.0, description="Cut-off of the first-order low-pass on the differentiated velocity "
                          "estimate that gives qdd_hat, Hz (estimate; 004 does not say).")

    def frequencies_hz(self) -> dict[str, float]:
        return {"acceleration_filter_hz": self.acceleration_filter_hz}

    @model_validator(mode="after")
    def _three_cartesian_axes(self) -> ModelBasedCompensationConfig:
        if self.space == "cartesian" and len(self.mu) != 3:
            raise KeyProblem("mu", f"{len(self.mu)} values for the 3 world axes x, y, z of "
                                   "space 'cartesian'")
        return self

    def check_device(self, device: Any) -> None:
        joints = len(getattr(device, "joints", ()))
        if self.space != "cartesian" and len(self.mu) != joints:
            raise KeyProblem("mu", f"{len(self.mu)} values for the {joints} device joints of "
                                   f"space {self.space!r}")


class PDCouplingConfig(StageConfig):
    """PD virtual coupling with gains normalised by the object mass (004, Sect. 3.1, Fig. 3)."""

    stage: Literal["pd_coupling"] = Field("pd_coupling", description="Stage kind.")
    natural_frequency_hz: Positive = Field(
        10.0, description="Natural frequency w / 2 pi of the object following the handle, Hz "
                          "(K = m w^2; estimate, 004 gives no value).")
    damping_ratio: NonNegative = Field(
        0.7, description="Damping ratio zeta of the object following the handle (B = 2 zeta m w; "
                         "0.7: 4.6 % overshoot; estimate, 004 gives no value).")
    mass_kg: Positive | None = Field(
        None, description="Object mass m the gains are normalised by, kg; null: the object mass "
                          "given to the chain by the environment.")

    def frequencies_hz(self) -> dict[str, float]:
        return {"natural_frequency_hz": self.natural_frequency_hz}

    def rendered_impedance(self, object_mass_kg: float) -> tuple[float, float]:
        m = self.mass_kg if self.mass_kg is not None else object_mass_kg
        w = 2.0 * math.pi * self.natural_frequency_hz
        return m * w * w, 2.0 * self.damping_ratio * m * w


class DamperCouplingConfig(StageConfig):
    """Pure damper between the handle and the virtual object."""

    stage: Literal["damper_coupling"] = Field("damper_coupling", description="Stage kind.")
    damping: NonNegative = Field(description="Coupling damping B, N s/m.")

    def rendered_impedance(self, object_mass_kg: float) -> tuple[float, float]:
        return 0.0, self.damping


class SpringDamperCouplingConfig(StageConfig):
    """Spring and damper in parallel between the handle and the virtual object."""

    stage: Literal["spring_damper_coupling"] = Field(
        "spring_damper_coupling", description="Stage kind.")
    stiffness: NonNegative = Field(description="Coupling stiffness K, N/m.")
    damping: NonNegative = Field(description="Coupling damping B, N s/m.")

    def rendered_impedance(self, object_mass_kg: float) -> tuple[float, float]:
        return self.stiffness, self.damping


class PassivityControllerConfig(StageConfig):
    """Time-domain passivity observer/controller (Hannaford and Ryu 2002) on the VE port."""

    stage: Literal["passivity_controller"] = Field(
        "passivity_controller", description="Stage kind.")
    enabled: Flag = Field(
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
    velocity_floor: Positive = Field(
        1e-3, description="Smallest speed used in alpha = -E / (T v^2), m/s (avoids the division "
                          "blow-up near rest).")
    max_damping: Positive = Field(
        100.0, description="Largest damping alpha the controller adds, N s/m: the damping the "
                           "device can render stably (estimate; set it per device).")
    window_s: Positive | None = Field(
        None, description="Observe only the energy of the last window_s seconds, s; null: since "
                          "the reset.")
    forgetting_time_s: Positive | None = Field(
        None, description="Time constant with which stored (positive) energy is forgotten, s; "
                          "null: kept.")

    @model_validator(mode="after")
    def _one_memory(self) -> PassivityControllerConfig:
        if self.window_s is not None and self.forgetting_time_s is not None:
            raise ValueError("give window_s or forgetting_time_s, not both")
        return self


class LowPassConfig(StageConfig):
    """First-order low-pass on the command accumulated so far."""

    stage: Literal["low_pass"] = Field("low_pass", description="Stage kind.")
    cutoff_hz: Positive = Field(description="Cut-off frequency f_c, Hz.")

    def frequencies_hz(self) -> dict[str, float]:
        return {"cutoff_hz": self.cutoff_hz}



class OptimalPostureConfig(StageConfig):
    """Drive a redundant arm's redundant joint to its posture target in the null space of the
    handle (003, Sect. 4): ``optimal``, the angle of least critical-joint torque for a contact
    on the virtual sphere at the handle's direction from its centre (the smoothed posture map of
    :mod:`study.devices.redundancy`); ``fixed``, the joint's home angle (the PHANTOM-like
    posture)."""

    stage: Literal["optimal_posture"] = Field("optimal_posture", description="Stage kind.")
    strategy: Literal["optimal", "fixed"] = Field(
        "optimal", description="optimal: the posture map's angle; fixed: the home angle.")
    redundant_joint: str = Field("joint3", description="The redundant joint it drives.")
    critical_joint: str = Field("joint4", description="The joint whose torque the optimal "
                                                      "posture minimises (003: the elbow).")
    sphere_centre: tuple[Real, Real, Real] = Field(
        (0.265, 0.0, -0.170), description="Centre of the virtual sphere of the posture map, "
                                          "world axes, m (study.devices.redundancy.SPHERE).")
    sphere_radius: Positive = Field(0.050, description="Its radius, m (003: 50 mm).")
    stiffness: NonNegative = Field(
        2.0, description="Gain of the redundant joint's posture loop, N m/rad (estimate: 003 "
                         "gives no gains).")
    damping: NonNegative = Field(
        0.1, description="Its damping, N m s/rad (estimate: at 0.02 the posture loop rings at "
                         "the home region of the sphere).")


class AdaptiveCancellationConfig(StageConfig):
    """Adaptive cancellation of the arm's dynamics (001 Eq. 7-13): the base parameters of
    ``tau_P = Y(q, qd, qdd) psi`` estimated online by recursive least squares from the handle's
    force sensor, and ``gain Y psi_hat`` fed forward."""

    stage: Literal["adaptive_cancellation"] = Field(
        "adaptive_cancellation", description="Stage kind.")
    needs_force_sensor: ClassVar[bool] = True
    """The estimate's target is the torque the arm absorbed, ``tau - J^T F_M``: it needs the
    force measured at the handle (a task that passes its sensor's reading to the chain)."""
    gain: Fraction = Field(0.7, description=(
        "K_C of 001 Eq. 13 on the dynamic part of the estimated manipulator torque (inertia, "
        "Coriolis, damping), one for every joint: the fraction fed forward (0: estimate only; "
        "estimate: 0.7 keeps a 300 N/m grip on the PHANTOM model stable, 1 does not)."))
    static_gain: Fraction = Field(1.0, description=(
        "Gain on the static part, gravity and joint springs Y(q, 0, 0) psi_hat (1: all)."))
    memory_s: Positive = Field(30.0, le=1.0e4, description=(
        "Time constant of the forgetting factor, s: lambda = exp(-T / memory_s) per tick "
        "(estimate: 001 does not give its update's memory; 30 s, one chirp, for a device whose "
        "parameters do not change within a trial)."))
    estimation_filter_hz: Positive = Field(20.0, description=(
        "Cut-off of the third-order low-pass applied alike to the encoder angles (whose "
        "filtered derivatives fill the regressor) and to the measured torque, Hz (estimate)."))
    acceleration_filter_hz: Positive = Field(100.0, description=(
        "Cut-off of the first-order low-pass on the differentiated velocity estimate that "
        "gives the feed-forward's acceleration, Hz (estimate; its lag limits how far up the "
        "cancellation holds)."))
    prior_scale: Positive = Field(1.0, le=10.0, description=(
        "Scale of the a priori model the estimate starts from: the device's rigid bodies and "
        "rotors (its URDF and armature) times this factor, with no joint friction, damping or "
        "stiffness (001: 'an a priori model' whose parameters adapt)."))
    initial_sd_nm: Positive = Field(0.05, description=(
        "Prior uncertainty of each parameter, as the RMS torque its error produces over the "
        "arm's reference states, N m (the initial covariance of the least squares)."))
    noise_sd_nm: Positive = Field(0.005, description=(
        "Standard deviation of the measured torque's noise after the estimation filter, N m "
        "(estimate): the data's weight against the prior's in the least squares."))
    adapt: Flag = Field(True, description="Update the estimate (false: the a priori model "
                                          "stays: a fixed model-based cancellation).")

    def frequencies_hz(self) -> dict[str, float]:
        return {"estimation_filter_hz": self.estimation_filter_hz,
                "acceleration_filter_hz": self.acceleration_filter_hz}
