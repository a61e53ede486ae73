"""The tasks a protocol can run (``task.type``).

The built-in tasks are registered here; a lab's package adds its own through the
``study.tasks`` entry-point group (:mod:`study.plugins`), each entry point naming a
:class:`~study.tasks.contract.TaskSpec`.
"""

from __future__ import annotations

from study.plugins import Registry
from study.tasks.check import task_declaration_problems
from study.tasks.contract import TaskSpec

__all__ = ["REGISTRY", "task_specs", "task_spec"]


def _builtins() -> tuple[TaskSpec, ...]:
    from study.tasks.pick_and_place import TASK as PICK_AND_PLACE
    from study.tasks.sphere_contact import TASK as SPHERE_CONTACT
    from study.tasks.transparency_chirp import TASK as TRANSPARENCY_CHIRP
    from study.tasks.wall_reach import TASK as WALL_REACH

    return WALL_REACH, PICK_AND_PLACE, SPHERE_CONTACT, TRANSPARENCY_CHIRP




REGISTRY: Registry[TaskSpec] = Registry("study.tasks", TaskSpec, _builtins, "task",
                                        check=task_declaration_problems)
"""The task registry."""


task_specs = REGISTRY.all
"""Every registered task by name: the built-ins, then the plug-ins'."""
task_spec = REGISTRY.get
"""The task called ``name`` (:class:`~study.errors.UnknownRecord`, a ``KeyError``, naming the registered ones if
there is none)."""
