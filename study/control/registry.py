"""The controller stages a protocol's ``controller.chain`` can name.

The built-in stages are registered here; a lab's package adds its own through the
``study.stages`` entry-point group (:mod:`study.plugins`), each entry point naming a
:class:`~study.control.contract.StageSpec`.
"""

from __future__ import annotations

from study.control.contract import StageSpec, stage_declaration_problems
from study.plugins import Registry
from study.control.stage_configs import (AdaptiveCancellationConfig, DamperCouplingConfig, GravityCompensationConfig,
                                         LowPassConfig, ModelBasedCompensationConfig,
                                         OptimalPostureConfig, PassivityControllerConfig,
                                         PDCouplingConfig, SpringDamperCouplingConfig)

__all__ = ["BUILTIN_STAGES", "REGISTRY", "stage_specs", "stage_spec"]

BUILTIN_STAGES: tuple[StageSpec, ...] = (
    StageSpec("gravity_compensation", GravityCompensationConfig,
              "study.control.compensation:GravityCompensation",
              description="gravity torques of the device model"),
    StageSpec("model_based_compensation", ModelBasedCompensationConfig,
              "study.control.compensation:ModelBasedCompensation", shaping_fields=("space",),
              description="inertia and viscous-friction compensation, 004 Eq. 4"),
    StageSpec("pd_coupling", PDCouplingConfig, "study.control.couplings:PDCoupling",
              description="PD coupling to the virtual object, gains normalised by its mass"),
    StageSpec("damper_coupling", DamperCouplingConfig, "study.control.couplings:DamperCoupling",
              description="damper between handle and virtual object"),
    StageSpec("spring_damper_coupling", SpringDamperCouplingConfig,
              "study.control.couplings:SpringDamperCoupling",
              description="spring and damper between handle and virtual object"),
    StageSpec("passivity_controller", PassivityControllerConfig,
              "study.control.passivity:PassivityController",
              shaping_fields=("observe", "mode", "window_s"),
              description="time-domain passivity observer/controller (Hannaford and Ryu 2002)"),
    StageSpec("low_pass", LowPassConfig, "study.control.filters:LowPass",
              description="first-order low-pass on the command"),
    StageSpec("optimal_posture", OptimalPostureConfig, "study.control.posture:OptimalPosture",
              shaping_fields=("strategy", "redundant_joint", "critical_joint", "sphere_centre",
                              "sphere_radius"),
              description="redundant joint to 003's optimal posture, in the handle's null space"),
    StageSpec("adaptive_cancellation", AdaptiveCancellationConfig,
              "study.control.adaptive:AdaptiveCancellation",
              description="dynamics cancelled by an online least-squares estimate, 001 Eq. 13"),
)
"""The stages this package ships, in the order the docs list them."""


REGISTRY: Registry[StageSpec] = Registry("study.stages", StageSpec, lambda: BUILTIN_STAGES,
                                         "stage", check=stage_declaration_problems)
"""The stage registry."""


stage_specs = REGISTRY.all
"""Every registered stage by name: the built-ins, then the plug-ins'."""
stage_spec = REGISTRY.get
"""The stage called ``name`` (:class:`~study.errors.UnknownRecord`, a ``KeyError``, naming the registered ones if
there is none)."""
