"""The report of a run folder, written into it (``study report DIR``): the one its protocol
chooses (:func:`~study.reports.registry.report_for`: its ``report`` key, else its study's, else
its task's registered report, else the generic one)."""

from __future__ import annotations

from pathlib import Path

from study.errors import RunFolderError
from study.files import PROTOCOL_FILE
from study.plugins import resolve
from study.protocol.load import load_spec
from study.reports.contract import Report, ReportSpec
from study.reports.registry import report_for

__all__ = ["write_report"]


def write_report(folder: Path) -> tuple[ReportSpec, Report]:
    """Choose the report of the run in ``folder`` and write it.

    Parameters
    ----------
    folder : pathlib.Path
        A run folder (its ``protocol.yaml`` says which report it gets).

    Returns
    -------
    (ReportSpec, Report)
        The report chosen, and what its ``write`` returned: the files it wrote into
        ``folder``, the analyses behind it, and its text and JSON forms.

    Raises
    ------
    RunFolderError
        If ``folder`` holds no protocol file.
    """
    folder = Path(folder)
    protocol_file = folder / PROTOCOL_FILE
    if not protocol_file.is_file():
        raise RunFolderError(f"{folder}: no {PROTOCOL_FILE} (is it a run folder?)")
    spec, _ = load_spec(protocol_file)
    chosen = report_for(spec.report, spec.study, str(spec.task.get("type")))
    return chosen, resolve(chosen.write)(folder)
