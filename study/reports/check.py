"""The checker of the report contract (:mod:`study.reports.contract`), as
:func:`study.tasks.check.check_task` is the task's: :func:`check_report` takes a registry record
and a finished run folder, writes the report twice into copies of the folder and requires a
:class:`~study.reports.contract.Report` both times: files inside the folder that exist and are
the same bytes both times, a renderable, JSON-serialisable data, and nothing of the run the user
wrote changed.

    from study.reports.check import check_report
    check_report(MY_REPORT, run_folder)
"""

from __future__ import annotations

import hashlib
import json
import shutil
import tempfile
from pathlib import Path
from typing import Any

from study.contract_check import ContractError, fail, resolved
from study.errors import StudyError
from study.reports.contract import Report, report_declaration_problems

__all__ = ["ContractError", "check_report"]


def _digests(folder: Path) -> dict[str, str]:
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _write(write: Any, run: Path, where: Path, problems: list[str]) -> tuple[Any, dict, dict]:
    copy = where / run.name
    shutil.copytree(run, copy)
    before = _digests(copy)
    report = write(copy)
    if not isinstance(report, Report):
        problems.append(f"write returned a {type(report).__name__}, not a Report (files, "
                        "results, render(), to_dict())")
        return report, before, {}
    return report, before, _digests(copy)


def check_report(spec: Any, folder: str | Path) -> list[str]:
    """Check a report's record and write it twice on copies of the run ``folder``.

    Returns
    -------
    list of str
        The names of the checks that passed.

    Raises
    ------
    ContractError
        Listing every problem found.
    """
    what = f"report {getattr(spec, 'name', spec)!r}"
    problems = report_declaration_problems(spec)
    fail(what, problems)
    write = resolved(spec.write, problems)
    fail(what, problems)
    run = Path(folder)
    with tempfile.TemporaryDirectory() as first, tempfile.TemporaryDirectory() as second:
        try:
            one, before, after = _write(write, run, Path(first), problems)
            two, _, again = _write(write, run, Path(second), problems)
        except StudyError:
            raise  # (the run does not suit the report: the user's error, said as it is)
        except Exception as exc:  # a plug-in's failure is its own, named with it
            fail(what, [f"writing the report raised {type(exc).__name__}: {exc}"])
        fail(what, problems)
        copy = Path(first) / run.name
        files = [Path(f) for f in one.files]
        outside = [str(f) for f in files if not f.resolve().is_relative_to(copy.resolve())]
        if outside:
            problems.append(f"files outside the run folder: {outside}")
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            problems.append(f"files listed but not written: {missing}")
        changed = [name for name, digest in before.items() if after.get(name) != digest]
        if changed:
            problems.append(f"it changed or removed files of the run: {changed}")
        if after != again:
            differ = sorted(k for k in set(after) | set(again) if after.get(k) != again.get(k))
            problems.append(f"writing it twice gave other files: {differ}")
        try:
            json.dumps(one.to_dict())
        except (TypeError, ValueError) as exc:
            problems.append(f"to_dict() is not JSON-serialisable ({exc})")
        if one.render() is None:
            problems.append("render() gave nothing to print")
    fail(what, problems)
    return ["declarations", "imports", "writes", "determinism", "json"]
