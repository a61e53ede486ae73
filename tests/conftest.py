"""Shared fixtures: a tiny protocol that runs in a few seconds, and the shipped 1-DOF device.

What the tests import by name lives in :mod:`tests.helpers`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import pytest

from study.devices.one_dof_config import OneDofDeviceConfig
from tests.helpers import TINY_PROTOCOL, one_dof_device_config


@pytest.fixture
def tiny_protocol(tmp_path: Path) -> Path:
    """Path of the tiny protocol written into a temporary folder."""
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY_PROTOCOL)
    return path


@pytest.fixture
def write_protocol(tmp_path: Path):
    """Write protocol text to a file and return its path."""
    def write(text: str, name: str = "p.yaml") -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path
    return write


@pytest.fixture(scope="session")
def make_device_config() -> Callable[..., OneDofDeviceConfig]:
    """Build the device of ``device_models/one_dof.yaml``, with field overrides."""
    return one_dof_device_config


@pytest.fixture(scope="session")
def device_config() -> OneDofDeviceConfig:
    """The default device of ``device_models/one_dof.yaml`` (frozen, so shared)."""
    return one_dof_device_config()
