"""Fixtures of the recording tests: small, deterministic sessions (:class:`tests.helpers.Sessions`)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.helpers import Sessions


@pytest.fixture
def sessions(tmp_path: Path) -> Sessions:
    return Sessions(tmp_path)
