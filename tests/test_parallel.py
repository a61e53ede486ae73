"""Local worker processes (study.parallel): they start from a clean interpreter with the
caller's environment, whenever the caller set it."""

from __future__ import annotations

import os

from study.parallel import map_in_order
from tests.helpers import environment_variable


def test_workers_see_the_environment_of_when_they_were_asked_for(monkeypatch):
    """Reference: this process's environment. A fork server keeps the environment it started
    with; the workers take the caller's each time."""
    monkeypatch.setenv("STUDY_TEST_WORKER_VARIABLE", "first")
    names = ["STUDY_TEST_WORKER_VARIABLE"] * 2
    assert map_in_order(environment_variable, names, jobs=2) == ["first", "first"]
    monkeypatch.setenv("STUDY_TEST_WORKER_VARIABLE", "second")
    assert map_in_order(environment_variable, names, jobs=2) == ["second", "second"]
    monkeypatch.delenv("STUDY_TEST_WORKER_VARIABLE")
    assert map_in_order(environment_variable, names, jobs=2) == [None, None]
    assert os.environ.get("STUDY_TEST_WORKER_VARIABLE") is None
