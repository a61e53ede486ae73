"""The pick-and-place task of the friction-compensation study (004, Sect. 3.2, Fig. 7): carry a
light object over a cylinder with a haptic arm, each virtual trial after a real one.

Its parameters (:mod:`~study.tasks.pick_and_place.params`), recorded fields and measures
(:mod:`~study.tasks.pick_and_place.fields`) are light; its loop
(:mod:`~study.tasks.pick_and_place.loop`) and the virtual guide it puts in the controller chain
(:mod:`~study.tasks.pick_and_place.guide`) are imported when a trial runs.
"""

from study.tasks.contract import HandLog, MotorInterface, TaskSpec
from study.tasks.pick_and_place.fields import FRICTION_MEASURES, FRICTION_STATE_FIELDS
from study.tasks.pick_and_place.params import FrictionTrialParams

__all__ = ["TASK"]

TASK = TaskSpec(
    name="pick_and_place",
    short_trial=("task.hold_s=0.1", "task.movement_time_range_s=[0.8, 0.8]"),
    params=FrictionTrialParams,
    device_types=("arm",),
    state_topic="/arm/state",
    state_title="study.ArmState",
    state_fields=FRICTION_STATE_FIELDS,
    measures=FRICTION_MEASURES,
    simulate="study.tasks.pick_and_place.loop:simulate",
    simulate_batch="study.tasks.pick_and_place.loop:simulate_batch",
    stability="study.tasks.pick_and_place.stability:margins",
    reference_trials=True,
    description="carry a light object over a cylinder with a haptic arm, after a real trial",
    hand_log=HandLog(position=tuple(f"handle_{a}_m" for a in "xyz"),
                     velocity=tuple(f"handle_v{a}_m_s" for a in "xyz"),
                     force=tuple(f"hand_force_{a}_n" for a in "xyz")),
    motor=MotorInterface(
        calls=("reach",), optional=("carries_load",),
        description="reach(start, via, end, rng, movement_time_range_s, *, object_mass, "
                    "gravity, substeps) -> the planned path of the object's centre (world, m): "
                    "sample(times_s), at(t_s), duration, start, end, and optionally "
                    "pushes(times_s) (a force on the hand, N) and held(times_s) (the held "
                    "fraction of the weight); carries_load false: no feedforward of the "
                    "object's weight"),
)
"""The task's record in the registry."""
