"""Tasks: the contract (:mod:`~study.tasks.contract`), the registry
(:mod:`~study.tasks.registry`), the result types (:mod:`~study.tasks.result`), the checker
(:mod:`~study.tasks.check`) and one package per task (``wall_reach``, ``pick_and_place``)."""

from study.lazy import lazy_exports

__all__ = ["TaskSpec", "TrialRecord", "TrialResult", "task_spec", "task_specs", "check_task"]

__getattr__, __dir__ = lazy_exports(__name__, {
    "TaskSpec": "study.tasks.contract",
    "TrialRecord": "study.tasks.result",
    "TrialResult": "study.tasks.result",
    "task_spec": "study.tasks.registry",
    "task_specs": "study.tasks.registry",
    "check_task": "study.tasks.check",
})
