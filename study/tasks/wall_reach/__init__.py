"""The wall-reach task: push into a virtual wall on the 1-DOF device and hold (000, Eq. 1).

Its parameters (:mod:`~study.tasks.wall_reach.params`), recorded fields and measures
(:mod:`~study.tasks.wall_reach.fields`) are light; its loop (:mod:`~study.tasks.wall_reach.loop`)
is imported when a trial runs.
"""

from study.environments.contract import CONTACT_1DOF
from study.tasks.contract import HandLog, MotorInterface, TaskSpec
from study.tasks.wall_reach.fields import MEASURES, STATE_FIELDS
from study.tasks.wall_reach.params import TrialParams

__all__ = ["TASK"]

TASK = TaskSpec(
    name="wall_reach",
    short_trial=("task.hold_s=0.1",),
    environment_kind=CONTACT_1DOF,
    params=TrialParams,
    device_types=("impedance_1dof",),
    state_topic="/device/state",
    state_title="study.DeviceState",
    state_fields=STATE_FIELDS,
    measures=MEASURES,
    simulate="study.tasks.wall_reach.loop:simulate",
    stability="study.tasks.wall_reach.stability:margins",
    description="reach into a virtual wall on a 1-DOF impedance device and hold",
    hand_log=HandLog(position=("position_m",), velocity=("velocity_m_s",),
                     force=("hand_force_n",)),
    motor=MotorInterface(
        calls=("reach",), optional=("pushes",),
        description="reach(t_s, start_m, target_m, rng) -> (equilibrium point, m, and its "
                    "velocity, m/s, at the times t_s; movement time, s); pushes(t_s, start_m, "
                    "target_m) -> a force on the hand beyond its impedance, N, or None"),
)
"""The task's record in the registry."""
