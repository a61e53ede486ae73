"""The transparency-chirp task: 001's test of a display's transparency, a force chirp rendered
on an arm held by a passive hand, measured at the handle's force sensor.

Its parameters (:mod:`~study.tasks.transparency_chirp.params`) and fields are light; its loop
(:mod:`~study.tasks.transparency_chirp.loop`) is imported when a trial runs.
"""

from study.tasks.contract import TaskSpec
from study.tasks.transparency_chirp.fields import MEASURES, STATE_FIELDS
from study.tasks.transparency_chirp.params import TransparencyChirpParams

__all__ = ["TASK"]

TASK = TaskSpec(
    name="transparency_chirp",
    short_trial=("task.duration_s=2.5", "task.end_hz=20.0"),
    params=TransparencyChirpParams,
    device_types=("arm",),
    state_topic="/arm/transparency",
    state_title="study.TransparencyChirp",
    state_fields=STATE_FIELDS,
    measures=MEASURES,
    simulate="study.tasks.transparency_chirp.loop:simulate",
    force_sensor=True,
    description="a 4 N force chirp against 50 N/m springs, passive hand (001's transparency test)",
)
"""The task's record in the registry."""
