"""The answering side of a participant model that answers nothing: the device alone (003's
tests) and a passive grip (001's passive user) are measured, not asked."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from study.errors import StudyError
from study.participants.contract import Question

__all__ = ["AnswersNothing"]


class AnswersNothing:
    """Mixin of a participant model with no answers: every question is left empty, and a power
    analysis (which simulates answers) is refused."""

    features: ClassVar[tuple[str, ...]] = ("none",)
    """A question may name ``none``; it is never answered."""
    silent_as: ClassVar[str] = "this participant model"
    """What the refusal calls the model."""

    def rate(self, measures: Mapping[str, float], questions: Sequence[Question],
             rng: np.random.Generator) -> dict[str, int | None]:
        """No answers: every question is left empty."""
        return {q.name: None for q in questions}

    @classmethod
    def rate_many(cls, question: Question, measures: Mapping[str, np.ndarray],
                  traits: Mapping[str, ArrayLike], bias: ArrayLike,
                  rng: np.random.Generator) -> np.ndarray:
        """Refused: the model gives no answers to simulate studies of."""
        raise StudyError(f"{cls.silent_as} answers no questions: a power analysis needs a "
                         "participant model that rates")
