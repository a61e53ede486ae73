"""What a protocol can name: every registered task, controller stage, participant model, logged
participant model, 1-DOF environment and report, built-in or a plug-in's, with the package that
registered it (``study protocol plugins``)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from study.control.registry import REGISTRY as STAGES
from study.environments.registry import REGISTRY as ENVIRONMENTS
from study.participants.registry import LOGGED_REGISTRY as LOGGED
from study.participants.registry import REGISTRY as PARTICIPANTS
from study.stats.registry import REGISTRY as ANALYSES
from study.tasks.registry import REGISTRY as TASKS

__all__ = ["PLUGIN_COLUMNS", "RegisteredPlugin", "registered_plugins"]


@dataclass(frozen=True)
class RegisteredPlugin:
    """One registry's record, as listed."""

    kind: str
    """What it is: ``task``, ``stage``, ``participant``, ``logged participant``,
    ``environment``, ``report`` or ``analysis method``."""
    name: str
    """The name a protocol gives it (a participant model's: ``model@task``)."""
    package: str
    """The distribution that registered it (``study`` for a built-in)."""
    description: str
    """Its one line."""

    def as_dict(self) -> dict[str, str]:
        """The record as JSON-ready values, keyed by :data:`PLUGIN_COLUMNS`."""
        return asdict(self)


PLUGIN_COLUMNS = ("kind", "name", "package", "description")
"""The fields of a :class:`RegisteredPlugin`, in order."""


def registered_plugins() -> list[RegisteredPlugin]:
    """Every registered record, by kind (tasks, stages, participant models, logged participant
    models, environments, reports, analysis methods), each kind's built-ins first, then its
    plug-ins'.

    Raises
    ------
    PluginError
        If an installed plug-in is broken (its registry refuses it).
    """
    from study.reports.registry import REGISTRY as REPORTS

    found = []
    for kind, registry in (("task", TASKS), ("stage", STAGES), ("participant", PARTICIPANTS),
                           ("logged participant", LOGGED), ("environment", ENVIRONMENTS),
                           ("report", REPORTS), ("analysis method", ANALYSES)):
        for name, spec in registry.all().items():
            found.append(RegisteredPlugin(kind, name, registry.origin(name), spec.description))
    return found
