"""No participant: the device alone, as in 003's Z-width tests (the hand off the handle).

A task that runs without a hand (``sphere_contact``) still runs through sessions, recordings and
reports that expect a participant; this model is that participant: no traits to draw, no
movement of its own (the task's constant push stands for the pressing hand) and no answers (a
device has no opinion: every question it is asked is left unanswered).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from study.participants.contract import Question
from study.participants.silent import AnswersNothing
from study.participants.population import DrawnParticipant, TraitDistribution, TraitRange

__all__ = ["DeviceAlone"]


@dataclass(frozen=True)
class DeviceAlone(AnswersNothing, DrawnParticipant):
    """The device alone (:mod:`study.participants.device_alone`)."""

    population: ClassVar[Mapping[str, TraitDistribution]] = {}
    trait_ranges: ClassVar[Mapping[str, TraitRange]] = {}
    silent_as: ClassVar[str] = "the device alone"

    @classmethod
    def draw(cls, population: Mapping[str, TraitDistribution], questions: Sequence[Question],
             rng: np.random.Generator) -> DeviceAlone:
        """The device alone: no traits, no response bias (it draws nothing from ``rng``)."""
        return cls(traits={}, biases={q.name: 0.0 for q in questions})
