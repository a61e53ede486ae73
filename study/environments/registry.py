"""The virtual environments a 1-DOF task's ``environment.type`` can name.

The built-in ones are registered here; a lab's package adds its own through the
``study.environments`` entry-point group (:mod:`study.plugins`), each entry point naming an
:class:`~study.environments.contract.EnvironmentSpec`. (The arm tasks render one scene each, which
their own parameters name.)
"""

from __future__ import annotations

from study.environments.contract import (CONTACT_1DOF, EnvironmentSpec,
                                         environment_declaration_problems)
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


REGISTRY: Registry[EnvironmentSpec] = Registry("study.environments", EnvironmentSpec, _builtins,
                                               "environment", check=environment_declaration_problems)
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
