"""The generic report of any run, and how ``study report`` picks a report."""

from __future__ import annotations

import re

import json
from pathlib import Path

import pytest

from study.cli import main
from study.errors import ProtocolError
from study.protocol import load_protocol, make_plan
from study.reports.generic import REPORT_FILE, write_generic_report
from study.reports.registry import GENERIC, report_for
from study.run.folder import load_trials
from study.run.runner import run_study
from tests.helpers import TINY_PROTOCOL


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("tiny")
    path = folder / "tiny.yaml"
    path.write_text(TINY_PROTOCOL)
    protocol = load_protocol(path)
    run_study(protocol, make_plan(protocol), folder / "run")
    return folder / "run"


def test_generic_report_counts_what_ran_and_runs_the_protocols_analysis(tiny_run) -> None:
    report = write_generic_report(tiny_run)
    trials = load_trials(tiny_run, kinds=None)
    assert report.status_counts() == trials["status"].value_counts().to_dict()
    assert sum(report.status_counts().values()) == len(trials) == 3 * 4 * 2
    assert [r.dv for r in report.results] == ["stiffness"]
    assert report.design()["factors"] == {"wall": ["soft", "hard"],
                                          "coupling": ["direct", "coupled"]}
    names = [p.name for p in report.files]
    assert names[:4] == [REPORT_FILE, "anova_table.md", "anova_table.tex", "anova_table.csv"]
    assert "stiffness_wall_x_coupling.png" in names and all(p.is_file() for p in report.files)
    text = (tiny_run / REPORT_FILE).read_text()
    assert "| ok | 24 |" in text and "## Repeated-measures ANOVA" in text


def test_study_report_uses_the_generic_report_without_one_of_its_own(tiny_run, capsys) -> None:
    assert main(["report", str(tiny_run), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["report"] == "generic" and out["anova"][0]["dv"] == "stiffness"


def test_report_choice() -> None:
    assert report_for(None, "tiny-wall", "wall_reach") is GENERIC
    assert report_for(None, "friction-compensation", "pick_and_place").name == \
        "friction_compensation"
    assert report_for("generic", "friction-compensation", "pick_and_place") is GENERIC


def test_a_protocol_naming_no_report_is_refused(write_protocol) -> None:
    from study.reports.registry import report_specs

    names = ", ".join(report_specs())
    with pytest.raises(ProtocolError, match=re.escape(f"report: 'tables' is not a report "
                                                      f"(reports: {names})")):
        load_protocol(write_protocol(TINY_PROTOCOL + "report: tables\n"))


def test_report_of_a_folder_that_is_no_run(tmp_path, capsys) -> None:
    assert main(["report", str(tmp_path)]) == 2
    assert "no protocol.yaml (is it a run folder?)" in capsys.readouterr().err


def test_write_report_chooses_by_the_run_folders_protocol(tiny_run, tmp_path) -> None:
    from study.errors import RunFolderError
    from study.reports.write import write_report

    chosen, report = write_report(tiny_run)
    assert chosen is GENERIC and all(p.is_file() for p in report.files)
    with pytest.raises(RunFolderError, match="no protocol.yaml"):
        write_report(tmp_path)
