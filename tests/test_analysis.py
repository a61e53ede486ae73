"""The analysis of a run folder refuses what it cannot trust, and keeps level labels as text."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from study.cli import main
from study.errors import DataError
from study.protocol import load_protocol, make_plan
from study.run.analysis import analyze_run
from study.run.runner import run_study
from tests.helpers import TINY_PROTOCOL


def _run(folder: Path, text: str = TINY_PROTOCOL) -> Path:
    path = folder / "p.yaml"
    path.write_text(text)
    protocol = load_protocol(path)
    run_study(protocol, make_plan(protocol), folder / "run")
    return folder / "run"


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    return _run(tmp_path_factory.mktemp("tiny"))


@pytest.fixture
def copy(tiny_run, tmp_path) -> Path:
    folder = tmp_path / "copy"
    shutil.copytree(tiny_run, folder)
    return folder


def _lines(folder: Path) -> list[str]:
    return (folder / "trials.csv").read_text().splitlines(keepends=True)


def _edit_cell(folder: Path, line: int, column: str, value: str) -> None:
    lines = _lines(folder)
    header = lines[0].rstrip("\n").split(",")
    cells = lines[line - 1].rstrip("\n").split(",")
    cells[header.index(column)] = value
    lines[line - 1] = ",".join(cells) + "\n"
    (folder / "trials.csv").write_text("".join(lines))


def test_a_finished_run_is_analysed(tiny_run) -> None:
    (result,) = analyze_run(tiny_run)
    assert result.dv == "stiffness" and result.warnings == ()


def test_level_labels_stay_what_they_are(tmp_path) -> None:
    # "1" and "1.0" are two levels; read as numbers they would be one
    text = TINY_PROTOCOL.replace("levels: {soft: 500.0, hard: 2000.0}",
                                 'levels: {"1": 500.0, "1.0": 1000.0, "NA": 2000.0}')
    (result,) = analyze_run(_run(tmp_path, text))
    assert sorted(result.levels["wall"]) == ["1", "1.0", "NA"]
    assert [e.df1 for e in result.effects if e.effect == "wall"] == [2]


@pytest.mark.parametrize("value, message", [
    ("abc", r"column stiffness: not a number: line 5 'abc'"),
    ("70", r"column stiffness: off the question's scale 1-7: line 5 \(70\)"),
    ("3.5", r"off the question's scale 1-7: line 5 \(3.5\)"),
])
def test_bad_cells_are_refused_by_line_and_column(copy, value, message) -> None:
    _edit_cell(copy, 5, "stiffness", value)
    with pytest.raises(DataError, match=message):
        analyze_run(copy)


def test_a_repeated_trial_is_refused(copy) -> None:
    lines = _lines(copy)
    (copy / "trials.csv").write_text("".join(lines + [lines[3]]))
    with pytest.raises(DataError, match=f"lines 4, {len(lines) + 1}: the same trial"):
        analyze_run(copy)


def test_a_last_line_cut_short_is_refused(copy) -> None:
    text = (copy / "trials.csv").read_text()
    (copy / "trials.csv").write_text(text[:-20])
    with pytest.raises(DataError, match=r"the last line is cut short"):
        analyze_run(copy)


def test_an_unfinished_run_needs_allow_incomplete(copy, capsys) -> None:
    lines = _lines(copy)
    kept = [lines[0]] + [line for line in lines[1:] if not line.startswith("sub-03,")]
    (copy / "trials.csv").write_text("".join(kept))
    manifest = json.loads((copy / "manifest.json").read_text())
    manifest["status"] = "interrupted"
    (copy / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(DataError, match=r"an unfinished run \(16 of 24 planned trials, status "
                                        r"'interrupted'\); finish it with study run --resume"):
        analyze_run(copy)
    assert main(["analyze", str(copy)]) == 2
    assert "--allow-incomplete" in capsys.readouterr().err
    (result,) = analyze_run(copy, allow_incomplete=True)
    assert result.n_subjects == 2
    assert result.warnings == ("analysed an unfinished run (16 of 24 planned trials, status "
                               "'interrupted')",)
    assert main(["analyze", str(copy), "--allow-incomplete"]) == 0
    assert "analysed an unfinished run" in capsys.readouterr().err


@pytest.mark.parametrize("content, message", [
    (bytes(range(128, 256)), "cannot be read as a comma-separated UTF-8 table"),
    (b"participant;session;trial;status\nsub-01;1;1;ok\n", "its header has no participant "
                                                            "column"),
])
def test_a_table_that_is_no_trials_csv_is_one_line(copy, capsys, content, message) -> None:
    (copy / "trials.csv").write_bytes(content)
    with pytest.raises(DataError, match=message):
        analyze_run(copy)
    assert main(["analyze", str(copy)]) == 2
    assert "Traceback" not in capsys.readouterr().err
