"""The sphere-contact task: 003's device-alone collision of a redundant arm with a virtual
sphere, whose stability a Z-width protocol maps over K, B, the contact point and the posture.

Its parameters (:mod:`~study.tasks.sphere_contact.params`) and fields are light; its loop
(:mod:`~study.tasks.sphere_contact.loop`) is imported when a trial runs.
"""

from study.tasks.contract import TaskSpec
from study.tasks.sphere_contact.fields import MEASURES, STATE_FIELDS
from study.tasks.sphere_contact.params import SphereContactParams

__all__ = ["TASK"]

TASK = TaskSpec(
    name="sphere_contact",
    short_trial=("task.time_limit_s=0.2",),
    params=SphereContactParams,
    device_types=("arm",),
    state_topic="/arm/contact",
    state_title="study.SphereContact",
    state_fields=STATE_FIELDS,
    measures=MEASURES,
    simulate="study.tasks.sphere_contact.loop:simulate",
    simulate_batch="study.tasks.sphere_contact.loop:simulate_batch",
    stability="study.tasks.sphere_contact.stability:margins",
    verdict=("unstable_contact", "marginal_contact"),
    description="a redundant arm pressed into a virtual sphere, hand off (003's Z-width test)",
)
"""The task's record in the registry."""
