"""A passive hand on the stylus: 001's "passive user interaction".

In 001's transparency test the user does not move: the display's force chirp moves the handle,
and the hand only holds it. This model is that hand, a grip of stiffness and damping from the
handle to a hand that stays put (its own inertia keeps it still at the chirp's frequencies). Each
participant draws its grip from a population; it answers no questions (the test measures the
display, not a judgement).

Population (estimates: a light fingertip grip, of the order of the finger-pad impedances
identified by Hajian and Howe 1997, J. Biomech. Eng. 119(1), 109-114; no source gives a
population for a stylus grip):

============================  ==================  =========================================
trait                         mean +- sd [bounds]
============================  ==================  =========================================
grip_stiffness (N/m)          300 +- 100 [100, 800]
grip_damping (N s/m)          2 +- 0.7 [0.5, 5]
============================  ==================  =========================================
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from study.participants.contract import Question
from study.participants.silent import AnswersNothing
from study.participants.population import (DrawnParticipant, TraitDistribution, TraitRange,
                                          draw_participant_traits)

__all__ = ["PassiveGrip", "DEFAULT_POPULATION", "TRAIT_RANGES"]

DEFAULT_POPULATION: Mapping[str, TraitDistribution] = {
    "grip_stiffness": TraitDistribution(mean=300.0, sd=100.0, min=100.0, max=800.0),
    "grip_damping": TraitDistribution(mean=2.0, sd=0.7, min=0.5, max=5.0),
}
"""The grip population (estimates, see the module docstring)."""

TRAIT_RANGES: Mapping[str, TraitRange] = {
    "grip_stiffness": TraitRange(0.0, 1.0e4, "N/m"),
    "grip_damping": TraitRange(0.0, 200.0, "N s/m"),
}
"""Physical ranges of the traits."""


@dataclass(frozen=True)
class PassiveGrip(AnswersNothing, DrawnParticipant):
    """A passive grip (:mod:`study.participants.passive_grip`)."""

    population: ClassVar[Mapping[str, TraitDistribution]] = DEFAULT_POPULATION
    trait_ranges: ClassVar[Mapping[str, TraitRange]] = TRAIT_RANGES
    silent_as: ClassVar[str] = "the passive grip"

    @classmethod
    def draw(cls, population: Mapping[str, TraitDistribution], questions: Sequence[Question],
             rng: np.random.Generator) -> PassiveGrip:
        """Draw a grip from ``population`` (missing traits take the defaults); no response
        biases are drawn (the grip answers nothing)."""
        traits, _ = draw_participant_traits(cls.population, population, [], rng,
                                            cls.trait_ranges)
        return cls(traits=traits, biases={q.name: 0.0 for q in questions})
