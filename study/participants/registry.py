"""The participant models a protocol can name (``participants.model``), per task.

The built-in models are registered here; a lab's package adds its own through the
``study.participants`` entry-point group (:mod:`study.plugins`), each entry point naming a
:class:`~study.participants.contract.ParticipantSpec`. A model is registered for one task, so
``synthetic`` names the synthetic participant of whichever task the protocol runs.
"""

from __future__ import annotations

from study.errors import UnknownRecord
from study.participants.carrier import CarrierParticipant
from study.participants.contract import LoggedSpec, ParticipantSpec
from study.participants.device_alone import DeviceAlone
from study.participants.logged import LoggedCarrier, LoggedReacher
from study.participants.passive_grip import PassiveGrip
from study.participants.synthetic import SyntheticParticipant
from study.participants.check import logged_declaration_problems, participant_declaration_problems
from study.plugins import Registry

__all__ = ["BUILTIN_PARTICIPANTS", "REGISTRY", "participant_specs",
           "participant_spec", "BUILTIN_LOGGED", "LOGGED_REGISTRY", "logged_spec"]

BUILTIN_PARTICIPANTS: tuple[ParticipantSpec, ...] = (
    ParticipantSpec("synthetic", "wall_reach", SyntheticParticipant,
                    "hand impedance on a minimum-jerk reach; Weber-law stiffness judgement",
                    fit="study.participants.synthetic_fit:fit_person"),
    ParticipantSpec("synthetic", "pick_and_place", CarrierParticipant,
                    "hand impedance on a via-point transfer; effort compared with a real trial",
                    fit="study.participants.carrier_fit:fit_person"),
    ParticipantSpec("device_alone", "sphere_contact", DeviceAlone,
                    "no hand on the handle (003's device-alone tests); answers nothing"),
    ParticipantSpec("passive_grip", "transparency_chirp", PassiveGrip,
                    "a hand that only holds the stylus (001's passive user); answers nothing"),
)
"""The models this package ships."""


def _key(spec: ParticipantSpec | LoggedSpec) -> str:
    """The key of a record bound to a task: ``name@task``."""
    return f"{spec.name}@{spec.task}"


REGISTRY: Registry[ParticipantSpec] = Registry(
    "study.participants", ParticipantSpec, lambda: BUILTIN_PARTICIPANTS, "participant model",
    key=_key, check=participant_declaration_problems)
"""The participant-model registry (keys ``name@task``)."""


def participant_specs() -> list[ParticipantSpec]:
    """Every registered participant model: the built-ins, then the plug-ins'."""
    return list(REGISTRY.all().values())


def participant_spec(name: str, task: str) -> ParticipantSpec:
    """The model called ``name`` for ``task``.

    Raises
    ------
    UnknownRecord
        With the names registered for that task, if there is none of that name.
    """
    try:
        return REGISTRY.get(f"{name}@{task}")
    except KeyError:
        names = sorted(s.name for s in participant_specs() if s.task == task)
        raise UnknownRecord(f"no participant model {name!r} for task {task} (models: "
                       f"{', '.join(names) or 'none'})") from None


BUILTIN_LOGGED: tuple[LoggedSpec, ...] = (
    LoggedSpec("wall_reach", LoggedReacher,
               "replays logged reaches along the travel, position- or force-driven"),
    LoggedSpec("pick_and_place", LoggedCarrier,
               "replays logged movements onto the transfer, position- or force-driven"),
)
"""The logged participant models this package ships (one per task whose participant moves a
handle)."""


LOGGED_REGISTRY: Registry[LoggedSpec] = Registry(
    "study.logged_participants", LoggedSpec, lambda: BUILTIN_LOGGED,
    "logged participant model", key=_key, check=logged_declaration_problems)
"""The logged-participant registry (keys ``logged@task``)."""


def logged_spec(task: str) -> LoggedSpec:
    """The logged participant model of ``task``.

    Raises
    ------
    UnknownRecord
        Naming the tasks that have one, if ``task`` has none.
    """
    try:
        return LOGGED_REGISTRY.get(f"logged@{task}")
    except KeyError:
        tasks = sorted(spec.task for spec in LOGGED_REGISTRY.all().values())
        raise UnknownRecord(f"task {task} has no logged participant model (tasks with one: "
                       f"{', '.join(tasks) or 'none'})") from None
