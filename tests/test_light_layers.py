"""The commands that need no physics load none: validate, plan, schema, analyze, report (of a run
without a study report of its own), power from a design and anova import neither Pinocchio nor
numba nor pymunk (``sys.modules`` after each, in a fresh process)."""

from __future__ import annotations

import pytest

from study.protocol import load_protocol, make_plan
from study.run.runner import run_study
from tests.helpers import in_fresh_process

_LIBRARY = ("import study.protocol, study.stats, study.run.analysis, study.reports.registry, "
            "study.reports.generic, study.reports.tables, study.reports.figures, "
            "study.studies.friction_compensation.report, study.tasks.registry; "
            "study.tasks.registry.task_specs(); study.reports.registry.report_specs()")
"""The library's light layers and their registries."""


@pytest.mark.long
def test_library_layers_and_light_commands_import_no_physics(tiny_protocol, tmp_path) -> None:
    """In one fresh process: the library's light layers, then the light commands one after the
    other, then (the check can fail) the arm device and a command that simulates."""
    protocol = load_protocol(tiny_protocol)
    run_study(protocol, make_plan(protocol), tmp_path / "run")
    commands = [["validate", "protocols/virtual_wall.yaml"],
                ["validate", "protocols/friction_compensation.yaml"],
                ["plan", "protocols/friction_compensation.yaml"],
                ["schema"],
                ["analyze", str(tmp_path / "run")],
                ["report", str(tmp_path / "run")],
                ["power", "--design", "2w", "--mu", "0", "0.5", "--sd", "1", "--r", "0.5", "--n",
                 "6", "--sims", "200"],
                ["anova", str(tmp_path / "run" / "trials.csv"), "--dv", "stiffness", "--within",
                 "wall", "coupling", "--subject", "participant", "--aggregate", "mean"]]
    steps = in_fresh_process(_LIBRARY, *commands, "import study.devices.arm",
                             ["check", tiny_protocol])
    assert all(step["code"] == 0 for step in steps), [s["stderr"] for s in steps]
    loaded = [step["physics"] for step in steps]
    assert loaded[:1 + len(commands)] == [[]] * (1 + len(commands))
    assert "pinocchio" in loaded[-2] and "pymunk" in loaded[-1]  # the check can fail


def test_a_run_loads_no_analysis_library(tiny_protocol, tmp_path) -> None:
    """``study run`` writes trials and recordings and analyses nothing, so its start-up leaves
    out pandas, statsmodels and matplotlib (scipy.signal, which the wall's vibration feature
    filters with, loads scipy.stats itself)."""
    libraries = ("pandas", "statsmodels", "matplotlib")
    steps = in_fresh_process(["run", tiny_protocol, "--out", tmp_path / "run"],
                             f"import sys; print([m for m in {libraries!r} if m in sys.modules])")
    assert steps[0]["code"] == 0, steps[0]["stderr"]
    assert steps[1]["stdout"].strip() == "[]"
