"""A task's motor interface is part of its contract: the participant models of the task provide
its calls, and the checkers and the protocol loader hold them to it. Logged participant models
are keyed ``logged@task``, as every task-bound record is ``name@task``, and have a behavioural
checker that replays a protocol's first logged person."""

from __future__ import annotations

import dataclasses

import pytest

from study.contract_check import ContractError
from study.participants.check import (check_logged, check_participant,
                                      logged_declaration_problems, motor_problems)
from study.participants.contract import LoggedSpec
from study.participants.logged import LoggedReacher
from study.participants.registry import LOGGED_REGISTRY, logged_spec, participant_specs
from study.participants.synthetic import SyntheticParticipant
from study.protocol import load_protocol
from study.tasks.contract import MotorInterface, task_declaration_problems
from study.tasks.registry import task_specs
from tests.helpers import REPO


def test_the_tasks_that_move_a_hand_declare_their_motor_interface() -> None:
    motors = {name: spec.motor for name, spec in task_specs().items()
              if name in ("wall_reach", "pick_and_place", "sphere_contact",
                          "transparency_chirp")}
    assert motors["wall_reach"].calls == motors["pick_and_place"].calls == ("reach",)
    assert motors["sphere_contact"] is None and motors["transparency_chirp"] is None
    tasks = task_specs()
    for spec in participant_specs():  # every registered model keeps its task's interface
        assert motor_problems(spec.model, tasks[spec.task].motor, spec.task) == [], spec
        motor = tasks[spec.task].motor
        assert ("motor" in check_participant(spec, motor=motor)) == (motor is not None)
    for spec in LOGGED_REGISTRY.all().values():
        assert motor_problems(spec.model, tasks[spec.task].motor, spec.task) == [], spec


def test_a_model_without_the_tasks_calls_is_named() -> None:
    class Mute(SyntheticParticipant):
        reach = None

    motor = task_specs()["wall_reach"].motor
    assert motor_problems(Mute, motor, "wall_reach") == [
        "'Mute' lacks reach() of the motor interface of task wall_reach"]
    assert motor_problems(Mute, None, "sphere_contact") == []
    broken = dataclasses.replace(task_specs()["wall_reach"], motor=MotorInterface(()))
    assert any(p.startswith("motor is a MotorInterface of member names")
               for p in task_declaration_problems(broken))


def test_logged_models_are_keyed_name_at_task() -> None:
    assert sorted(LOGGED_REGISTRY.all()) == ["logged@pick_and_place", "logged@wall_reach"]
    assert logged_spec("wall_reach").model is LoggedReacher
    with pytest.raises(KeyError, match="task sphere_contact has no logged participant model "
                                       r"\(tasks with one: pick_and_place, wall_reach\)"):
        logged_spec("sphere_contact")


def test_the_logged_checker_replays_the_first_logged_person() -> None:
    protocol = load_protocol(REPO / "protocols" / "logged_wall.yaml")
    assert check_logged(logged_spec("wall_reach"), protocol) == [
        "declarations", "motor", "replay", "determinism", "handle track", "answers"]


def test_a_broken_logged_model_is_refused_with_its_problems() -> None:
    class NoTrack(LoggedReacher):
        handle_track = None
        reach = None

    spec = LoggedSpec("wall_reach", NoTrack)
    assert logged_declaration_problems(spec) == [f"{NoTrack!r} has no handle_track()"]
    protocol = load_protocol(REPO / "protocols" / "logged_wall.yaml")
    with pytest.raises(ContractError, match="has no handle_track"):
        check_logged(spec, protocol)
    del NoTrack.handle_track
    with pytest.raises(ContractError, match="lacks reach\\(\\) of the motor interface"):
        check_logged(spec, protocol)
    assert logged_declaration_problems("LoggedReacher") == [
        "a logged participant model's record is a LoggedSpec, found str"]


def test_without_logged_people_the_checker_says_so() -> None:
    protocol = load_protocol(REPO / "protocols" / "virtual_wall.yaml")
    with pytest.raises(ContractError, match="the protocol has no logged people to replay"):
        check_logged(logged_spec("wall_reach"), protocol)
