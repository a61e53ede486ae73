"""The commands that need no physics load none: validate, plan, schema, analyze, report (of a run
without a study report of its own), power from a design and anova import neither Pinocchio nor
numba nor pymunk (``python -X importtime``, in fresh processes)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from study.protocol import load_protocol, make_plan
from study.runner import run_study

REPO = Path(__file__).resolve().parents[1]
HEAVY = re.compile(r"\|\s+(pinocchio|numba|pymunk)(\.|\s*$)", re.M)


def _imported_heavy(*args: str) -> list[str]:
    done = subprocess.run([sys.executable, "-X", "importtime", "-m", "study.cli", *args],
                          capture_output=True, text=True, cwd=REPO)
    assert done.returncode == 0, done.stderr[-2000:]
    return sorted({m.group(1) for m in HEAVY.finditer(done.stderr)})


def test_library_layers_import_no_physics() -> None:
    done = subprocess.run([sys.executable, "-X", "importtime", "-c",
                           "import study.protocol, study.stats, study.analysis, "
                           "study.reports.registry, study.reports.generic, study.reports.tables, "
                           "study.reports.figures, study.studies.friction_compensation.report, "
                           "study.tasks.registry; study.tasks.registry.task_specs(); "
                           "study.reports.registry.report_specs()"],
                          capture_output=True, text=True, cwd=REPO)
    assert done.returncode == 0, done.stderr[-2000:]
    assert sorted({m.group(1) for m in HEAVY.finditer(done.stderr)}) == []
    # the check can fail: the arm device does load Pinocchio
    done = subprocess.run([sys.executable, "-X", "importtime", "-c", "import study.devices.arm"],
                          capture_output=True, text=True, cwd=REPO)
    assert "pinocchio" in {m.group(1) for m in HEAVY.finditer(done.stderr)}


@pytest.mark.parametrize("args", [
    ["validate", "protocols/virtual_wall.yaml"],
    ["validate", "protocols/friction_compensation.yaml"],
    ["plan", "protocols/friction_compensation.yaml"],
    ["schema"],
])
def test_protocol_commands_import_no_physics(args) -> None:
    assert _imported_heavy(*args) == []


def test_analysis_commands_import_no_physics(tiny_protocol, tmp_path) -> None:
    protocol = load_protocol(tiny_protocol)
    run_study(protocol, make_plan(protocol), tmp_path / "run")
    assert _imported_heavy("analyze", str(tmp_path / "run")) == []
    assert _imported_heavy("report", str(tmp_path / "run")) == []
    assert _imported_heavy("power", "--design", "2w", "--mu", "0", "0.5", "--sd", "1", "--r",
                           "0.5", "--n", "6", "--sims", "200") == []
    assert _imported_heavy("anova", str(tmp_path / "run" / "trials.csv"), "--dv", "stiffness",
                           "--within", "wall", "coupling", "--subject", "participant",
                           "--aggregate", "mean") == []
