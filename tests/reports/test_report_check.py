"""Tests of the report checker (study.reports.check): every built-in report keeps its contract on
the session's small run of its study, and broken records are refused with their problem named."""

from __future__ import annotations

import dataclasses
import random
from pathlib import Path

import pytest

from study.contract_check import ContractError
from study.reports.check import check_report
from study.reports.registry import report_specs

RUNS = {"generic": "virtual_wall", "friction_compensation": "friction_compensation",
        "optimal_posture": "optimal_posture", "transparency": "transparency"}
"""A shipped protocol's small run for each built-in report."""


def test_every_builtin_report_has_a_run_here():
    builtin = {name for name, spec in report_specs().items() if spec.write.startswith("study.")}
    assert set(RUNS) == builtin


@pytest.mark.parametrize("report", sorted(RUNS))
def test_the_builtin_reports_keep_their_contract(report, small_runs):
    assert check_report(report_specs()[report], small_runs.path(RUNS[report])) == [
        "declarations", "imports", "writes", "determinism", "json"]


class _Written:
    def __init__(self, files):
        self.files, self.results = files, []

    def render(self):
        return "a report"

    def to_dict(self):
        return {"files": [str(f) for f in self.files]}


def _returns_a_dict(folder: Path):
    return {"files": []}


def _writes_a_random_number(folder: Path):
    path = folder / "noise.txt"
    path.write_text(str(random.random()))
    return _Written([path])


def _overwrites_the_trials(folder: Path):
    (folder / "trials.csv").write_text("")
    return _Written([folder / "trials.csv"])


@pytest.mark.parametrize("write, problem", [
    ("_returns_a_dict", "write returned a dict, not a Report"),
    ("_writes_a_random_number", "writing it twice gave other files: ['noise.txt']"),
    ("_overwrites_the_trials", "it changed or removed files of the run: ['trials.csv']"),
    ("_nowhere", "has no '_nowhere'"),
])
def test_broken_reports_are_refused_with_their_problem(write, problem, small_runs):
    spec = dataclasses.replace(report_specs()["generic"],
                               write=f"tests.reports.test_report_check:{write}")
    with pytest.raises(ContractError, match=problem.replace("[", r"\[").replace("]", r"\]")):
        check_report(spec, small_runs.path("virtual_wall"))


def test_study_check_checks_the_report_on_a_given_run(small_runs):
    """``study check P --run DIR`` adds the report's check on copies of the run; without a run
    it says the report was not checked, and why."""
    from tests.helpers import study_command

    protocol, run = small_runs.protocol_file("virtual_wall"), small_runs.path("virtual_wall")
    done = study_command("check", protocol, "--run", run)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[-1] == "report generic: ok (declarations, imports, writes, determinism, json)"
    assert "analysis method rm_anova: ok (" in done.stdout
    done = study_command("check", protocol)
    assert done.stdout.splitlines()[-1] == (
        "report generic: not checked: it needs a finished run of the protocol (--run DIR)")
