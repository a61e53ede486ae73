"""The contract of a participant model, and the questions it answers.

A participant model is who performs a task's trials: drawn once per participant from a
population (:meth:`ParticipantModel.draw`), it moves the handle through the task's motor
interface (the task calls it; a wall reach and a pick-and-place need different movements), and
after each trial it answers the questionnaire from that trial's measures
(:meth:`ParticipantModel.rate`). The answers never come from a task's loop: the session calls the
task for the physics and the participant model for the answers, and the digital twin redraws
the answers of many simulated studies at once from the same measures
(:meth:`ParticipantModel.rate_many`).

A model plugs in through a :class:`ParticipantSpec` in the registry
(:mod:`study.participants.registry`): a protocol's ``participants.model`` (default
``synthetic``) names it for the protocol's task.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from study.participants.population import TraitDistribution, TraitRange

__all__ = ["Question", "ParticipantModel", "ParticipantSpec", "LoggedSpec"]


@dataclass(frozen=True)
class Question:
    """A Likert item as the participant sees it."""

    name: str
    """Item name (the ``trials.csv`` column)."""
    scale: tuple[int, int]
    """Lowest and highest answer."""
    feature: str
    """What it asks about: one of the participant model's ``features``."""


@runtime_checkable
class ParticipantModel(Protocol):
    """One drawn participant (structural type: a class need not inherit from it)."""

    population: ClassVar[Mapping[str, TraitDistribution]]
    """The model's default population, trait -> distribution (a protocol overrides traits)."""
    trait_ranges: ClassVar[Mapping[str, TraitRange]]
    """Physical range of traits that have one: a protocol's distribution must lie inside, and
    draws are truncated to it (may be empty)."""
    features: ClassVar[tuple[str, ...]]
    """What a question may ask about (``trial.questions.*.feature``)."""
    traits: Mapping[str, float]
    """This participant's trait values."""
    biases: Mapping[str, float]
    """This participant's response bias per question, latent units."""

    @classmethod
    def draw(cls, population: Mapping[str, TraitDistribution], questions: Sequence[Question],
             rng: np.random.Generator) -> ParticipantModel:
        """A participant from ``population`` (missing traits take :attr:`population`'s), with a
        response bias per question, drawn from ``rng`` only."""

    def rate(self, measures: Mapping[str, float], questions: Sequence[Question],
             rng: np.random.Generator) -> dict[str, int | None]:
        """Answers to the questionnaire after one trial, from its measures; None for an item
        the participant cannot answer (nothing to compare with)."""

    @staticmethod
    def rate_many(question: Question, measures: Mapping[str, np.ndarray],
                  traits: Mapping[str, ArrayLike], bias: ArrayLike,
                  rng: np.random.Generator) -> np.ndarray:
        """Answers to one question for many trials at once (the same model as :meth:`rate`):
        measures of one shape, traits and bias broadcastable to it."""


@dataclass(frozen=True)
class ParticipantSpec:
    """A participant model in the registry.

    Attributes
    ----------
    name : str
        What a protocol's ``participants.model`` says (``synthetic``, ...).
    task : str
        The task whose trials it performs (its motor side is that task's).
    model : type
        The :class:`ParticipantModel` class.
    description : str
        One line for listings.
    fit : str or None
        ``"module:function"`` of the model's fitter (:mod:`study.participants.fitting`):
        ``fit(person, context) -> PersonFit``, its traits estimated from a logged person;
        None: the model cannot be fitted.
    """

    name: str
    task: str
    model: Any
    description: str = ""
    fit: str | None = None


@dataclass(frozen=True)
class LoggedSpec:
    """A task's logged participant model in the registry (:mod:`study.participants.logged`):
    it replays logged people through the task's motor interface.

    Attributes
    ----------
    task : str
        The task whose trials it performs.
    model : type
        The class: ``from_log(person, config, rater, ratings_from_log)`` makes a participant,
        ``for_trial(k)`` binds it to planned trial ``k``, ``frame_of(params)`` gives the
        geometry a log is laid onto, ``trial_length_s(params, replay)`` how long a trial of
        it lasts, ``handle_track(samples)`` the handle's path in a recording of it,
        ``modes`` the modes the task can drive; a bound participant has the task's motor
        interface (:class:`~study.tasks.contract.MotorInterface`) and ``rate``.
    description : str
        One line for listings.
    name : str
        ``logged``: registered, as every task's model is, under ``name@task``.
    """

    task: str
    model: Any
    description: str = ""
    name: str = "logged"
