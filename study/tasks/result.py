"""What a simulated trial gives: the task's physics (:class:`TrialRecord`), and with the
participant's answers the row a session records (:class:`TrialResult`)."""

from __future__ import annotations

from typing import Any, Mapping, NamedTuple, Sequence

import numpy as np

__all__ = ["TrialRecord", "TrialResult", "answer_trial"]


class TrialRecord(NamedTuple):
    """The physics of one simulated trial, as a task's ``simulate`` returns it."""

    status: str
    """``ok``, ``unstable`` (the loop diverged and was stopped) or ``time_limit``."""
    period_ns: int
    """Controller period, ns."""
    samples: dict[str, np.ndarray]
    """One array per state field of the task, one value per controller sample."""
    measures: dict[str, float]
    """Summary measures of the trial (``trials.csv`` columns), in the task's order."""

    @property
    def n_samples(self) -> int:
        """Number of controller samples."""
        return len(next(iter(self.samples.values())))

    @property
    def duration_s(self) -> float:
        """Simulated duration, s."""
        return self.n_samples * self.period_ns / 1e9


class TrialResult(NamedTuple):
    """One trial as a session records it: its physics and the participant's answers."""

    record: TrialRecord
    """The physics, as the task's ``simulate`` returned it."""
    ratings: dict[str, int | None]
    """Answer per question; None where the participant gave none (an unstable trial, a real
    reference trial, nothing to compare with)."""

    @classmethod
    def answered(cls, record: TrialRecord, ratings: Mapping[str, int | None]) -> TrialResult:
        """``record`` with the participant's ``ratings``."""
        return cls(record, dict(ratings))

    # the record's fields and properties, read through (documented on TrialRecord)
    status = property(lambda self: self.record.status, doc="The record's status.")
    period_ns = property(lambda self: self.record.period_ns,
                         doc="The record's controller period, ns.")
    samples = property(lambda self: self.record.samples, doc="The record's samples.")
    measures = property(lambda self: self.record.measures, doc="The record's measures.")
    n_samples = property(lambda self: self.record.n_samples,
                         doc="The record's number of controller samples.")
    duration_s = property(lambda self: self.record.duration_s,
                          doc="The record's simulated duration, s.")


def answer_trial(participant: Any, questions: Sequence[Any], kind: str, record: TrialRecord,
                 rng: np.random.Generator) -> TrialResult:
    """The trial with the participant's answers, drawn from the trial's generator after its
    physics (:meth:`~study.participants.contract.ParticipantModel.rate`): none for a real
    reference trial (``kind == "real"``) or an unstable one."""
    if kind == "real" or record.status == "unstable":
        return TrialResult.answered(record, {q.name: None for q in questions})
    return TrialResult.answered(record, participant.rate(record.measures, list(questions), rng))
