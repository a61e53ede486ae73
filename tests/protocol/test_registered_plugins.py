"""Tests of the listing of what a protocol can name (study.protocol.plugins)."""

from __future__ import annotations

from study.participants.registry import REGISTRY as PARTICIPANTS
from study.protocol.plugins import PLUGIN_COLUMNS, registered_plugins
from study.tasks.registry import REGISTRY as TASKS


def test_every_registry_is_listed_kind_by_kind():
    found = registered_plugins()
    kinds = [p.kind for p in found]
    order = ["task", "stage", "participant", "logged participant", "environment", "report",
             "analysis method"]
    assert sorted(set(kinds), key=order.index) == order
    assert kinds == sorted(kinds, key=order.index)  # one block per kind, in that order
    assert [p.name for p in found if p.kind == "task"] == list(TASKS.all())
    assert [p.name for p in found if p.kind == "participant"] == list(PARTICIPANTS.all())
    assert {p.package for p in found} == {"study"}
    assert list(found[0].as_dict()) == list(PLUGIN_COLUMNS)
