"""Tests of each condition's predicted margins (study.protocol.margins).

Reference: Colgate's closed form b - KT/2 - |B| of the shipped virtual-wall study's direct walls
(b = 0.5 N s/m, T = 1 ms, B = 1 N s/m), and the hand's damping added to the device's b."""

from __future__ import annotations

import pytest

from study.errors import StudyError
from study.protocol import load_protocol
from study.protocol.margins import predicted_margins
from tests.helpers import REPO, TRANSPARENCY_PROTOCOL


def test_each_condition_gets_colgates_margin_alone_and_hand_held():
    protocol = load_protocol(REPO / "protocols" / "virtual_wall.yaml")
    margins = predicted_margins(protocol)
    hand = margins.hand_damping
    assert hand == protocol.participant_model.model.population["hand_damping"].mean > 0
    assert [c.condition for c in margins.conditions] == [c.name for c in protocol.conditions]
    for c in margins.conditions:
        # the hand adds its damping to the device's: the margin grows by exactly that much
        assert c.hand_held["wall"] == pytest.approx(c.device_alone["wall"] + hand)
    direct = {c.condition: c for c in margins.conditions}["hard-direct"]
    assert direct.device_alone["wall"] == pytest.approx(0.5 - 2000.0 * 1e-3 / 2 - 1.0)
    assert direct.levels == {"wall": "hard", "coupling": "direct"}
    data = margins.as_dict()
    assert list(data) == ["hand_damping", "conditions"]
    assert list(data["conditions"][0]) == ["condition", "levels", "device_alone", "hand_held"]


def test_a_task_without_a_stability_function_predicts_none():
    with pytest.raises(StudyError, match="predicts no passivity margins"):
        predicted_margins(load_protocol(TRANSPARENCY_PROTOCOL))
