"""The controller block of an arm protocol: rate, velocity estimate and the chain of stages.

The chain is a list of stage configurations told apart by their ``stage`` key; the kinds it
admits are those of the stage registry (:mod:`study.control.registry`), built-ins and plug-ins,
read when this module is imported.
"""

from __future__ import annotations

from typing import Annotated, Union

from pydantic import Field, model_validator

from study.control.registry import stage_spec, stage_specs
from study.control.sampling import ControllerConfig, check_below_nyquist
from study.control.stage_configs import PassivityControllerConfig
from study.quantities import KeyProblem, Positive

__all__ = ["StageConfigUnion", "ControllerChainConfig", "chain_structure", "structure_difference"]

StageConfigUnion = Annotated[
    Union[tuple(spec.config for spec in stage_specs().values())],  # type: ignore[misc]
    Field(discriminator="stage"),
]
"""Any registered stage's configuration, told apart by its ``stage`` key."""


class ControllerChainConfig(ControllerConfig):
    """The controller block of a protocol: its rate and velocity estimate (as a 1-DOF device's
    controller, :class:`~study.control.sampling.ControllerConfig`) and its stages."""

    velocity_filter_hz: Positive = Field(
        100.0, description="Cut-off of the low-pass on differentiated encoder angles, Hz (used "
                           "by the device's velocity estimate).")
    chain: tuple[StageConfigUnion, ...] = Field((), description="Stages, run in this order each "
                                                                "tick.")

    def check_device(self, device) -> None:
        """Refuse a device a stage of the chain cannot run on (each stage's
        :meth:`~study.control.contract.StageConfig.check_device`), before any trial runs.

        Raises
        ------
        study.quantities.KeyProblem
            Naming ``controller.chain[i].KEY`` of the stage that does not fit.
        """
        for i, stage in enumerate(self.chain):
            try:
                stage.check_device(device)
            except KeyProblem as problem:
                raise KeyProblem(f"controller.chain[{i}].{problem.key}", problem.message) from None

    @model_validator(mode="after")
    def _one_passivity_controller(self) -> ControllerChainConfig:
        if sum(isinstance(s, PassivityControllerConfig) for s in self.chain) > 1:
            raise ValueError("a chain has at most one passivity_controller")
        for i, stage in enumerate(self.chain):
            check_below_nyquist({f"chain[{i}].{name}": f
                                 for name, f in stage.frequencies_hz().items()}, self.rate_hz)
        return self


def chain_structure(config: ControllerChainConfig) -> tuple:
    """What a batch of trials must share to run in one chain: the rate, the velocity filter, the
    stages in order and the fields that shape a stage's computation (its spec's
    ``shaping_fields``; every other parameter may differ from trial to trial)."""
    return (config.rate_hz, config.velocity_filter_hz,
            *((s.stage, *(repr(getattr(s, f)) for f in stage_spec(s.stage).shaping_fields))
              for s in config.chain))


def structure_difference(first: ControllerChainConfig, other: ControllerChainConfig) -> str:
    """The first thing that keeps ``other`` out of a batch with ``first``, in words."""
    for name in ("rate_hz", "velocity_filter_hz"):
        if getattr(first, name) != getattr(other, name):
            return f"{name} ({getattr(other, name)} against {getattr(first, name)})"
    stages, others = [s.stage for s in first.chain], [s.stage for s in other.chain]
    if stages != others:
        return f"its stages ({others} against {stages})"
    for i, (a, b) in enumerate(zip(first.chain, other.chain)):
        for name in stage_spec(a.stage).shaping_fields:
            if getattr(a, name) != getattr(b, name):
                return (f"chain[{i}] ({a.stage}) {name}: {getattr(b, name)!r} against "
                        f"{getattr(a, name)!r}")
    return "its structure"  # pragma: no cover - chain_structure has no other parts
