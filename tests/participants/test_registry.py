"""participants.model selects the participant model through the registry, per task."""

from __future__ import annotations

import pytest

from study.errors import ProtocolError
from study.participants.carrier import CarrierParticipant
from study.participants.registry import participant_spec
from study.participants.synthetic import SyntheticParticipant
from study.protocol import load_protocol
from tests.helpers import FRICTION_PROTOCOL, TINY_PROTOCOL


def test_synthetic_names_each_tasks_own_model(write_protocol) -> None:
    assert load_protocol(write_protocol(TINY_PROTOCOL)).participant_model.model is \
        SyntheticParticipant
    assert load_protocol(FRICTION_PROTOCOL).participant_model.model is CarrierParticipant
    assert participant_spec("synthetic", "pick_and_place").model is CarrierParticipant


def test_an_unknown_model_is_a_protocol_error(write_protocol) -> None:
    text = TINY_PROTOCOL.replace("  count: 3\n", "  count: 3\n  model: logged\n")
    with pytest.raises(ProtocolError, match=r":\d+: participants.model: 'logged' is not a "
                                            r"participant model of task wall_reach "
                                            r"\(models: synthetic\)"):
        load_protocol(write_protocol(text))
    with pytest.raises(KeyError, match="no participant model 'logged' for task wall_reach"):
        participant_spec("logged", "wall_reach")
