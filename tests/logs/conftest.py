"""A small run of the tiny wall protocol, whose recordings the logged-participant tests replay."""

from __future__ import annotations

from pathlib import Path

import pytest

from study.protocol import load_protocol
from study.protocol.plan import make_plan
from study.run.runner import run_study
from tests.helpers import TINY_PROTOCOL


@pytest.fixture(scope="session")
def logged_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished run of the tiny wall protocol with 3 participants (its recordings are the
    logs)."""
    folder = tmp_path_factory.mktemp("logged") / "run"
    protocol_file = folder.parent / "tiny.yaml"
    protocol_file.write_text(TINY_PROTOCOL, encoding="utf-8")
    protocol = load_protocol(protocol_file)
    run_study(protocol, make_plan(protocol), folder)
    return folder
