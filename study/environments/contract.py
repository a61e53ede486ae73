"""The contract of a virtual environment a 1-DOF task renders: its configuration, its
construction and its tick.

A protocol's ``environment.type`` names one. It plugs in through an :class:`EnvironmentSpec` in
the environment registry (:mod:`study.environments.registry`): a configuration model (pydantic,
with ``type: Literal[name]``), the class that renders it (an import string, loaded when a trial
runs) and the kind of task it serves (:data:`CONTACT_1DOF`: a task that asks it for a force at
each sample, and names that kind in its ``TaskSpec.environment_kind``). An environment may record fields of
its own per controller sample and report measures of its own per trial; a protocol's recording
and ``trials.csv`` then carry them after the task's (:attr:`EnvironmentSpec.state_fields`,
:attr:`EnvironmentSpec.measures`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from pydantic import BaseModel
from study.plugins import resolve

__all__ = ["EnvironmentSpec", "ContactEnvironment", "CONTACT_1DOF",
           "environment_declaration_problems"]

CONTACT_1DOF = "contact_1dof"
"""The environments of a 1-DOF task: a :class:`ContactEnvironment`, asked each controller sample
for the force to render at the measured position and velocity."""


@runtime_checkable
class ContactEnvironment(Protocol):
    """A built environment of a 1-DOF task (structural type)."""

    proxy_m: float
    """Where the environment holds its rendered point (the wall's proxy), m; NaN if it has none."""

    def reset(self, handle_position_m: float) -> None:
        """Start a trial with the handle at ``handle_position_m`` and the environment at rest."""

    def force(self, x_m: float, v_m_s: float) -> float:
        """The force to render for one controller sample from the measured position (m) and
        estimated velocity (m/s), N; advances the environment by one period."""

    def sample_values(self) -> dict[str, float]:
        """This sample's values of the spec's ``state_fields`` (none by default)."""

    def measures(self) -> dict[str, float]:
        """The trial's values of the spec's ``measures``, at its end."""


@dataclass(frozen=True)
class EnvironmentSpec:
    """An environment kind in the registry."""

    name: str
    """The ``environment.type`` a protocol writes."""
    config: type[BaseModel]
    """Its configuration model (``type: Literal[name]``; light: pydantic only)."""
    implementation: str
    """``"module:Class"``; ``Class(config, period_s)`` renders one trial's environment."""
    serves: str
    """The kind of task it serves (:data:`CONTACT_1DOF`): the tasks whose
    ``environment_kind`` is this can name it in their ``environment`` section."""
    state_fields: tuple[tuple[str, str], ...] = ()
    """(name, description with unit) of each per-sample field it records after the task's."""
    measures: tuple[str, ...] = ()
    """Summary measures it reports after the task's (``trials.csv`` columns)."""
    impedances: str | None = None
    """``"module:function"``: ``function(config, period_s) -> {label: H}``, each impedance
    ``H(z)`` it renders at the handle (force per sampled position), for the passivity
    prediction of ``study plan --stability``; None: it predicts none."""
    description: str = ""
    """One line for listings."""

    def build(self, config: BaseModel, period_s: float) -> ContactEnvironment:
        """The environment of one trial (its class imported now)."""

        return resolve(self.implementation)(config, period_s)


def environment_declaration_problems(spec: Any) -> list[str]:
    """What is wrong with an environment's record as declared (no import, no run): the registry
    refuses a plug-in with any of these problems, and
    :func:`study.environments.check.check_environment` starts from them."""
    if not isinstance(spec, EnvironmentSpec):
        return [f"an environment's record is an EnvironmentSpec, found {type(spec).__name__}"]
    problems = []
    if not isinstance(spec.implementation, str) or ":" not in spec.implementation:
        problems.append(f"implementation is not an import string 'module:Class', found "
                        f"{spec.implementation!r}")
    field = getattr(spec.config, "model_fields", {}).get("type")
    if field is None or getattr(field.annotation, "__args__", None) != (spec.name,):
        problems.append(f"config {getattr(spec.config, '__name__', spec.config)!r} needs a field "
                        f"type: Literal[{spec.name!r}]")
    return problems
