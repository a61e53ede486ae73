"""The notebooks in analysis/ run top to bottom on a small run."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

from study.protocol import load_protocol, make_plan
from study.runner import run_study

ANALYSIS = Path(__file__).resolve().parents[1] / "analysis"
NOTEBOOKS = sorted(ANALYSIS.glob("*.ipynb"))


@pytest.fixture(scope="module")
def small_runs(tmp_path_factory):
    """Small runs of every shipped protocol (3 participants; the device-alone Z-width study:
    its one participant on two stiffness levels; the transparency study: two participants and
    short chirps), by protocol name."""
    from tests.helpers import small_optimal_posture

    runs = {}
    base = tmp_path_factory.mktemp("notebook")
    for path in sorted((ANALYSIS.parent / "protocols").glob("*.yaml")):
        if path.stem == "optimal_posture":
            protocol = load_protocol(small_optimal_posture(base))
        elif path.stem == "transparency":  # two grips, 10 s chirps at 001's sweep rate
            protocol = load_protocol(path, participants=2,
                                     overrides=("task.duration_s=10.0", "task.end_hz=33.0"))
        else:
            protocol = load_protocol(path, participants=3)
        runs[path.stem] = base / path.stem
        run_study(protocol, make_plan(protocol), runs[path.stem], jobs=2)
    return runs


def test_every_study_has_a_notebook():
    names = {p.stem for p in NOTEBOOKS}
    shipped = {p.stem for p in (ANALYSIS.parent / "protocols").glob("*.yaml")}
    assert shipped <= names and "power" in names


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, small_runs, monkeypatch):
    monkeypatch.setenv("STUDY_RUN", str(small_runs.get(path.stem, small_runs["virtual_wall"])))
    monkeypatch.setenv("POWER_SIMS", "400")
    monkeypatch.setenv("POWER_POOL", "4")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    book = nbformat.read(path, as_version=4)
    NotebookClient(book, timeout=600, kernel_name="python3",
                   resources={"metadata": {"path": str(ANALYSIS)}}).execute()
    errors = [o for c in book.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors
