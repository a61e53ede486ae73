"""A non-editable install of the package runs protocols copied out of the repository: the
device models and the published values it needs ship inside it (package data)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_installed_package_runs_a_protocol_outside_the_repository(tmp_path) -> None:
    source = tmp_path / "source"
    shutil.copytree(REPO, source, ignore=shutil.ignore_patterns(
        ".git", ".venv", "data", "__pycache__", "*.egg-info", "build", "node_modules"),
        symlinks=True)
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                    "--no-build-isolation", "--no-index", "--target", str(site), str(source)],
                   check=True, capture_output=True, text=True)
    assert (site / "study" / "device_models" / "virtuose_6d_positioning.urdf").is_file()
    assert (site / "study" / "studies" / "friction_compensation" / "published.json").is_file()
    shutil.rmtree(source)
    lab = tmp_path / "lab"
    lab.mkdir()
    for name in ("virtual_wall.yaml", "friction_compensation.yaml"):
        shutil.copy(REPO / "protocols" / name, lab / name)
    # the installed copy only: the repository is neither the working folder nor on the path
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "STUDY_DEVICE_MODELS")}
    env["PYTHONPATH"] = str(site)
    run = [sys.executable, "-P", "-c", "import sys, study.cli; sys.exit(study.cli.main())"]
    where = subprocess.run([sys.executable, "-P", "-c", "import study; print(study.__file__)"],
                           env=env, cwd=lab, capture_output=True, text=True, check=True)
    assert where.stdout.startswith(str(site))
    for args in (["validate", "virtual_wall.yaml"],
                 ["run", "virtual_wall.yaml", "--out", "wall", "--participants", "2"],
                 ["validate", "friction_compensation.yaml"],
                 ["run", "friction_compensation.yaml", "--out", "friction", "--participants", "1",
                  "--set", "task.hold_s=0.1"]):
        done = subprocess.run(run + args, env=env, cwd=lab, capture_output=True, text=True)
        assert done.returncode == 0, (args, done.stderr)
    assert len((lab / "wall" / "trials.csv").read_text().splitlines()) == 1 + 2 * 18
    assert len((lab / "friction" / "trials.csv").read_text().splitlines()) == 1 + 32
