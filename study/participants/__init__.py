"""Participant models: who performs the trials, and how they answer the questionnaire.

The contract (:mod:`~study.participants.contract`) and the registry
(:mod:`~study.participants.registry`) are the plug-in point; the built-in synthetic models are
the wall-reach participant (:mod:`~study.participants.synthetic`) and the object carrier of the
friction study (:mod:`~study.participants.carrier`).
"""

from study.participants.contract import ParticipantModel, ParticipantSpec, Question
from study.participants.minimum_jerk import minimum_jerk
from study.participants.ordinal import category_probabilities, draw_rating, even_cutpoints
from study.participants.perception import WallFeatures, wall_features
from study.participants.population import TraitDistribution, draw_trait
from study.participants.registry import participant_spec, participant_specs
from study.participants.synthetic import DEFAULT_POPULATION, FEATURES, SyntheticParticipant

__all__ = [
    "ParticipantModel",
    "ParticipantSpec",
    "Question",
    "participant_spec",
    "participant_specs",
    "minimum_jerk",
    "category_probabilities",
    "draw_rating",
    "even_cutpoints",
    "WallFeatures",
    "wall_features",
    "TraitDistribution",
    "draw_trait",
    "DEFAULT_POPULATION",
    "FEATURES",
    "SyntheticParticipant",
]
