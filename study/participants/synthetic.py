"""A synthetic participant for the wall-reach task.

Motor side: the arm is a linear impedance (endpoint mass, damping and stiffness) whose equilibrium
point follows a minimum-jerk reach from the start position to a target beyond the wall, then holds
(Flash and Hogan 1985). Reach amplitude and duration vary from trial to trial with
signal-dependent motor noise (Harris and Wolpert 1998).

Perceptual side: after the trial the participant judges features computed from that trial's
forces and motion (:mod:`study.participants.perception`), perceived with Weber-law noise, and
answers each Likert item through a cumulative-probit model (:mod:`study.participants.ordinal`)
with a personal gain and a personal bias per item.

Default population (every value can be replaced in the protocol's ``participants.population``):
============================  ==================  ===============================================
trait                          default             source
============================  ==================  ===============================================
hand_mass (kg)                 1.5 +- 0.3 [1, 2]  endpoint mass 1-2 kg, Tsuji et al. 1995
hand_damping (N s/m)           10 +- 3 [5, 20]    5-20 N s/m, Tsuji et al. 1995
hand_stiffness (N/m)           400 +- 120         200-1000 N/m, lower during movement than in
                               [200, 1000]        posture: Mussa-Ivaldi et al. 1985, Gomi and
                                                  Kawato 1997
movement_time (s)              0.7 +- 0.1         0.6-1.2 s for 30-40 cm reaches (Flash and
                               [0.4, 1.2]         Hogan 1985); shorter reaches are faster
motor_noise (1)                0.05 +- 0.015      endpoint SD a few % of amplitude, growing with
                               [0, 0.15]          command size (Harris and Wolpert 1998)
stiffness_weber (1)            0.22 +- 0.05       stiffness JND ~23 % (Jones and Hunter 1990),
                               [0.08, 0.4]        8-22 % (Tan et al. 1995)
stiffness_reference (N/m)      1000 +- 250        estimate: the stiffness a participant calls
                               [400, 2500]        "neither soft nor hard"
vibration_threshold (N)        0.05 +- 0.015      estimate of a just-noticeable force buzz at a
                               [0.02, 0.1]        stylus, 20-300 Hz
rating_gain (1/log unit)       2.0 +- 0.4         estimate: latent units per log-unit of feature
                               [0.8, 3.5]
rating_bias (latent units)     0 +- 0.5           estimate: response style, one per item
============================  ==================  ===============================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Mapping

import numpy as np
from numpy.typing import ArrayLike

from study.devices.axes import Hand
from study.participants.contract import Question
from study.participants.minimum_jerk import minimum_jerk
from study.participants.ordinal import draw_ratings
from study.participants.population import DrawnParticipant, TraitDistribution, TraitRange

__all__ = ["DEFAULT_POPULATION", "TRAIT_RANGES", "FEATURES", "SyntheticParticipant", "judgement",
           "rate_many", "RATED_MEASURES", "STIFFNESS_FLOOR_N_PER_M", "population_hand"]

DEFAULT_POPULATION: dict[str, TraitDistribution] = {
    "hand_mass": TraitDistribution(mean=1.5, sd=0.3, min=1.0, max=2.0),
    "hand_damping": TraitDistribution(mean=10.0, sd=3.0, min=5.0, max=20.0),
    "hand_stiffness": TraitDistribution(mean=400.0, sd=120.0, min=200.0, max=1000.0),
    "movement_time": TraitDistribution(mean=0.7, sd=0.1, min=0.4, max=1.2),
    "motor_noise": TraitDistribution(mean=0.05, sd=0.015, min=0.0, max=0.15),
    "stiffness_weber": TraitDistribution(mean=0.22, sd=0.05, min=0.08, max=0.4),
    "stiffness_reference": TraitDistribution(mean=1000.0, sd=250.0, min=400.0, max=2500.0),
    "vibration_threshold": TraitDistribution(mean=0.05, sd=0.015, min=0.02, max=0.1),
    "rating_gain": TraitDistribution(mean=2.0, sd=0.4, min=0.8, max=3.5),
    "rating_bias": TraitDistribution(mean=0.0, sd=0.5),
}

TRAIT_RANGES: dict[str, TraitRange] = {
    # Estimates of what a person can be, wider than any population above: a protocol's
    # distribution must lie inside, and draws are truncated to them.
    "hand_mass": TraitRange(0.1, 10.0, "kg"),            # a fingertip grip .. a braced arm
    "hand_damping": TraitRange(0.0, 200.0, "N s/m"),
    "hand_stiffness": TraitRange(0.0, 5000.0, "N/m"),    # relaxed .. a co-contracted arm
    "movement_time": TraitRange(0.1, 10.0, "s"),
    "motor_noise": TraitRange(0.0, 1.0, "(fraction)"),
    "stiffness_weber": TraitRange(0.01, 1.0, "(fraction)"),  # it divides: above 0
    "stiffness_reference": TraitRange(1.0, 1.0e5, "N/m"),
    "vibration_threshold": TraitRange(1.0e-3, 10.0, "N"),
    "rating_gain": TraitRange(0.0, 10.0, "latent units per log unit"),
    "rating_bias": TraitRange(-10.0, 10.0, "latent units"),  # 10: every answer at one end
}
"""Physical range of each trait (estimates; see :class:`~study.participants.population.TraitRange`)."""

FEATURES = ("felt_stiffness", "smoothness")
"""Features a question can ask about: how stiff the wall felt (higher = stiffer) and how free of
vibration the contact was (higher = smoother)."""

STIFFNESS_FLOOR_N_PER_M = 1.0
"""Felt stiffness a wall never felt is judged at, N/m (the softest)."""


@dataclass(frozen=True)
class SyntheticParticipant(DrawnParticipant):
    """One participant's traits (:class:`~study.participants.population.DrawnParticipant`);
    behaviour per trial is drawn from the trial's generator."""

    population: ClassVar[Mapping[str, TraitDistribution]] = DEFAULT_POPULATION
    trait_ranges: ClassVar[Mapping[str, TraitRange]] = TRAIT_RANGES
    features: ClassVar[tuple[str, ...]] = FEATURES

    def reach(self, t_s: np.ndarray, start_m: float, target_m: float,
              rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, float]:
        """Equilibrium-point trajectory of this trial's reach.

        Returns
        -------
        position_m, velocity_m_s : numpy.ndarray
            Hand equilibrium point at each time in ``t_s``.
        duration_s : float
            This trial's movement time, s.
        """
        noise = self.traits["motor_noise"]
        amplitude = (target_m - start_m) * (1.0 + noise * rng.standard_normal())
        duration = self.traits["movement_time"] * math.exp(noise * rng.standard_normal())
        position, velocity = minimum_jerk(t_s, start_m, start_m + amplitude, duration)
        return position, velocity, duration

    def rate(self, measures: Mapping[str, float], questions: list[Question],
             rng: np.random.Generator) -> dict[str, int]:
        """Answers to the questionnaire after one trial.

        The felt stiffness is perceived on a log scale with SD equal to the Weber fraction;
        ``felt_stiffness`` compares it with the participant's reference stiffness and
        ``smoothness`` falls with the logarithm of the vibration in units of the participant's
        detection threshold.
        """
        values = {name: np.array([measures[name]]) for name in RATED_MEASURES}
        return {q.name: int(rate_many(q, values, self.traits, self.biases[q.name], rng)[0])
                for q in questions}

    @staticmethod
    def rate_many(question: Question, measures: Mapping[str, np.ndarray],
                  traits: Mapping[str, ArrayLike], bias: ArrayLike,
                  rng: np.random.Generator) -> np.ndarray:
        """Answers to one question for many trials at once: :func:`rate_many`."""
        return rate_many(question, measures, traits, bias, rng)


RATED_MEASURES = ("felt_stiffness_n_per_m", "vibration_rms_n")
"""Measures of a trial (:class:`~study.participants.perception.WallFeatures`) the answers use."""


def rate_many(question: Question, measures: Mapping[str, np.ndarray],
              traits: Mapping[str, ArrayLike], bias: ArrayLike,
              rng: np.random.Generator) -> np.ndarray:
    """Answers to one question for many trials at once (same model as :meth:`rate`).

    Parameters
    ----------
    question : Question
        The item.
    measures : mapping of str to numpy.ndarray
        :data:`RATED_MEASURES` of the trials, all of one shape.
    traits : mapping of str to array_like
        Trait values, broadcastable to that shape.
    bias : array_like
        The participants' response bias on this item, broadcastable to that shape.
    rng : numpy.random.Generator
        Perceptual and response noise.
    """
    eta = judgement(question.feature, measures["felt_stiffness_n_per_m"],
                    measures["vibration_rms_n"], traits, rng)
    return draw_ratings(eta + np.asarray(bias), question.scale, rng)


def judgement(feature: str, felt_stiffness_n_per_m: np.ndarray, vibration_rms_n: np.ndarray,
              traits: Mapping[str, ArrayLike], rng: np.random.Generator) -> np.ndarray:
    """Latent judgement of a feature, before the participant's bias, for many trials at once.

    Parameters
    ----------
    feature : str
        One of :data:`FEATURES`.
    felt_stiffness_n_per_m, vibration_rms_n : numpy.ndarray
        The trials' features (same shape).
    traits : mapping of str to array_like
        Trait values, each a scalar or broadcastable to the features' shape.
    rng : numpy.random.Generator
        Perceptual noise (one draw per trial for ``felt_stiffness``, none for ``smoothness``).

    Returns
    -------
    numpy.ndarray
        Latent mean of the answer, in units of the ordinal model's latent noise.
    """
    gain = np.asarray(traits["rating_gain"])
    if feature == "felt_stiffness":
        felt = np.maximum(felt_stiffness_n_per_m, STIFFNESS_FLOOR_N_PER_M)
        perceived = np.log(felt) + np.asarray(traits["stiffness_weber"]) * rng.standard_normal(felt.shape)
        return gain * (perceived - np.log(traits["stiffness_reference"]))
    if feature == "smoothness":
        buzz = vibration_rms_n / np.asarray(traits["vibration_threshold"])
        return gain * (0.5 - np.log1p(buzz))
    raise ValueError(f"unknown feature {feature!r} (known: {', '.join(FEATURES)})")


def population_hand() -> Any:
    """The synthetic participant population's mean hand (Tsuji et al. 1995; Mussa-Ivaldi et al.
    1985): a :class:`~study.devices.axes.Hand` for the linear analyses of a device held by it."""

    P = DEFAULT_POPULATION
    return Hand(P["hand_mass"].mean, P["hand_damping"].mean, P["hand_stiffness"].mean)
