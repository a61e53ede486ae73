"""The passivity each condition of a protocol is predicted to have, before any trial runs
(``study plan --stability``): Colgate's margins of the rendering, by the task's stability
function, with the device alone and with the participant population's mean hand on it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from study.errors import StudyError
from study.protocol.validated import Protocol

__all__ = ["ConditionMargins", "PredictedMargins", "predicted_margins"]


@dataclass(frozen=True)
class ConditionMargins:
    """The predicted margins of one condition."""

    condition: str
    """The condition's name."""
    levels: dict[str, str]
    """Its level of each factor."""
    device_alone: dict[str, float]
    """Margin of each rendered element (the task's labels), N s/m, the device on its own;
    negative: passivity is not guaranteed."""
    hand_held: dict[str, float]
    """The same with :attr:`PredictedMargins.hand_damping` added to the device's damping."""

    def as_dict(self) -> dict[str, Any]:
        """The margins as JSON-ready values."""
        return {"condition": self.condition, "levels": dict(self.levels),
                "device_alone": self.device_alone, "hand_held": self.hand_held}


@dataclass(frozen=True)
class PredictedMargins:
    """The predicted margins of every condition of a protocol."""

    hand_damping: float
    """The hand held on the handle: the mean ``hand_damping`` of the participant population
    (the model's, updated by the protocol's ``participants.population``), N s/m; 0 for a
    population without one."""
    conditions: tuple[ConditionMargins, ...]
    """Per condition, in the protocol's condition order."""

    def as_dict(self) -> dict[str, Any]:
        """The prediction as JSON-ready values."""
        return {"hand_damping": self.hand_damping,
                "conditions": [c.as_dict() for c in self.conditions]}


def predicted_margins(protocol: Protocol) -> PredictedMargins:
    """Colgate's margins of each condition's rendering, device alone and hand held.

    Parameters
    ----------
    protocol : Protocol
        A loaded protocol whose task predicts margins (``TaskSpec.stability``).

    Returns
    -------
    PredictedMargins
        The margins, N s/m, and the hand damping they assume, N s/m.

    Raises
    ------
    StudyError
        If the protocol's task has no stability function.
    """
    task = protocol.task
    if task.stability is None:
        raise StudyError(f"task {task.name} predicts no passivity margins (its TaskSpec has no "
                         "stability function)")
    population = {**protocol.participant_model.model.population,
                  **protocol.spec.participants.population}
    hand = population["hand_damping"].mean if "hand_damping" in population else 0.0
    conditions = []
    for condition in protocol.conditions:
        params = protocol.trial_params(condition)
        conditions.append(ConditionMargins(condition.name, dict(condition.levels),
                                           task.stability_margins(params),
                                           task.stability_margins(params, hand)))
    return PredictedMargins(hand, tuple(conditions))
