"""Shared fixtures: a tiny protocol that runs in a few seconds, the shipped 1-DOF device, and
the session's small runs of the shipped protocols (:mod:`tests.runs`).

What the tests import by name lives in :mod:`tests.helpers`.

Hypothesis profiles: ``full`` (the default: each test's own number of examples) and ``fast``
(``make test-fast``: 15 % of them, for the edit-test loop; tests whose number of examples is
the point scale their bounds with :func:`tests.helpers.examples`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable

import pytest
from hypothesis import settings

from study.devices.one_dof_config import OneDofDeviceConfig
from tests.helpers import TINY_PROTOCOL, one_dof_device_config
from tests.runs import SmallRuns

settings.register_profile("full", settings.get_profile("default"))
settings.register_profile("fast", max_examples=15)
settings.load_profile("full")


class _DaskCluster:
    """A dask.distributed LocalCluster of two worker processes (one thread each), started when a
    test first asks for it and closed after the last test of this process that uses it: an idle
    cluster's heartbeats cost about 0.15 of a core for as long as it lives (measured once,
    over 30 s, on a 2-core machine)."""

    def __init__(self) -> None:
        self._cluster = None

    def address(self) -> str:
        if self._cluster is None:
            distributed = pytest.importorskip("dask.distributed")
            self._cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1,
                                                     processes=True, dashboard_address=None)
        return self._cluster.scheduler_address

    def close(self) -> None:
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None


_DASK = _DaskCluster()


@pytest.fixture
def dask_scheduler() -> str:
    """The address of the test process's dask.distributed LocalCluster, for the tests of
    distributed runs (mark them ``xdist_group("dask")``: they run one after another on one
    worker, first, and share one cluster)."""
    return _DASK.address()


def pytest_runtest_teardown(item, nextitem) -> None:
    if "dask_scheduler" in item.fixturenames and (
            nextitem is None or "dask_scheduler" not in nextitem.fixturenames):
        _DASK.close()


def pytest_sessionfinish(session) -> None:
    _DASK.close()


@pytest.fixture(scope="session")
def small_runs(tmp_path_factory) -> SmallRuns:
    """The session's small runs of the shipped protocols, shared by every pytest-xdist worker
    (read-only; :meth:`~tests.runs.SmallRuns.copy` one to write into it)."""
    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    runs = SmallRuns(shared / "small-runs")
    yield runs
    changed = runs.changed()
    if changed:
        pytest.fail("a test wrote into a shared run (copy it first): " + ", ".join(changed))


@pytest.fixture(scope="session")
def shipped_runs(tmp_path_factory):
    """Full runs of the shipped protocols, each run once per worker when a test first asks for
    it (:class:`~study.fidelity.runs.ShippedRuns`); the tests that use it share the
    ``xdist_group("shipped_runs")``, so that one worker runs each protocol once. A test may
    write a report into a run, not change its trials."""
    from study.fidelity import ShippedRuns

    runs = ShippedRuns(Path(__file__).resolve().parents[1] / "protocols",
                       tmp_path_factory.mktemp("shipped"))
    yield runs
    runs.close()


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


def pytest_collection_modifyitems(config, items):
    """The tests of distributed runs first, then the longest (the full-size reproductions, the
    notebooks, then the tests marked ``long``): on pytest-xdist workers that take tests in order,
    the short ones then fill the end evenly."""
    def weight(item) -> int:
        if "dask_scheduler" in item.fixturenames:
            return -1  # together, so that their cluster closes after them
        for rank, marker in enumerate(("reproduction", "notebook", "long")):
            if item.get_closest_marker(marker):
                return rank
        return 3

    items.sort(key=weight)  # stable: otherwise in collection order
