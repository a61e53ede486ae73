"""The virtual environments a 1-DOF task's ``environment.type`` can name.

The built-in ones are registered here; a lab's package adds its own through the
``study.environments`` entry-point group (:mod:`study.plugins`), each entry point naming an
:class:`~study.environments.contract.EnvironmentSpec`. (The arm tasks render one scene each, which
their own parameters name.)
"""

from __future__ import annotations

from study.environments.contract import CONTACT_1DOF, EnvironmentSpec
from study.plugins import Registry

__all__ = ["REGISTRY", "environment_specs", "environment_spec", "environments_of"]


def _builtins() -> tuple[EnvironmentSpec, ...]:
    from study.environments.switched_config import (SWITCHED_MEASURES, SWITCHED_STATE_FIELDS,
                                                    SwitchedEnvironmentConfig)
    from study.environments.virtual_wall_config import VirtualWallConfig

    return (
        EnvironmentSpec("virtual_wall", VirtualWallConfig,
                        "study.environments.virtual_wall:VirtualWall", CONTACT_1DOF,
                        impedances="study.environments.impedances:virtual_wall",
                        description="000's wall, optionally through a virtual coupling"),
        EnvironmentSpec("switched_environment", SwitchedEnvironmentConfig,
                        "study.environments.switched:SwitchedEnvironment", CONTACT_1DOF,
                        state_fields=SWITCHED_STATE_FIELDS, measures=SWITCHED_MEASURES,
                        impedances="study.environments.impedances:switched_environment",
                        description="002's two environments switched, with or without its "
                                    "hybrid-passivity guard"),
    )


def _problems(spec: EnvironmentSpec) -> list[str]:
    problems = []
    if not isinstance(spec.implementation, str) or ":" not in spec.implementation:
        problems.append(f"implementation is not an import string 'module:Class', found "
                        f"{spec.implementation!r}")
    field = getattr(spec.config, "model_fields", {}).get("type")
    if field is None or getattr(field.annotation, "__args__", None) != (spec.name,):
        problems.append(f"config {getattr(spec.config, '__name__', spec.config)!r} needs a field "
                        f"type: Literal[{spec.name!r}]")
    return problems


REGISTRY: Registry[EnvironmentSpec] = Registry("study.environments", EnvironmentSpec, _builtins,
                                               "environment", check=_problems)
"""The environment registry."""

environment_specs = REGISTRY.all
"""Every registered environment by name: the built-ins, then the plug-ins'."""
environment_spec = REGISTRY.get
"""The environment called ``name`` (:class:`~study.errors.UnknownRecord`, a ``KeyError``, naming the registered ones if
there is none)."""


def environments_of(kind: str) -> list[EnvironmentSpec]:
    """The environments of ``kind`` (a task's ``environment_kind``): those its ``environment``
    section can be, in registry order."""
    return [spec for spec in environment_specs().values() if spec.serves == kind]
