"""The toy reach's synthetic participant: the platform's hand impedance, judging precision."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from study.participants.contract import ParticipantSpec
from study.participants.ordinal import draw_ratings
from study.participants.population import DrawnParticipant, TraitDistribution


@dataclass(frozen=True)
class ToyParticipant(DrawnParticipant):
    population: ClassVar = {
        "hand_mass": TraitDistribution(mean=1.5, sd=0.3, min=1.0, max=2.0),
        "hand_damping": TraitDistribution(mean=10.0, sd=3.0, min=5.0, max=20.0),
        "hand_stiffness": TraitDistribution(mean=400.0, sd=120.0, min=200.0, max=1000.0),
        "movement_time": TraitDistribution(mean=0.3, sd=0.05, min=0.2, max=0.4),
        "rating_gain": TraitDistribution(mean=2.0, sd=0.4, min=0.8, max=3.5),
        "rating_bias": TraitDistribution(mean=0.0, sd=0.5),
    }
    features: ClassVar = ("precision",)

    def rate(self, measures, questions, rng):
        values = {"final_error_m": np.array([measures["final_error_m"]])}
        return {q.name: int(self.rate_many(q, values, self.traits, self.biases[q.name], rng)[0])
                for q in questions}

    @staticmethod
    def rate_many(question, measures, traits, bias, rng):
        error = np.maximum(measures["final_error_m"], 1e-6)
        eta = np.asarray(traits["rating_gain"]) * (np.log(0.005) - np.log(error))
        return draw_ratings(eta + 0.3 * rng.standard_normal(error.shape) + np.asarray(bias),
                            question.scale, rng)


PARTICIPANT = ParticipantSpec("synthetic", "toy_reach", ToyParticipant, "toy hand")
