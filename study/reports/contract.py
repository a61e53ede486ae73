"""The contract of a study report: what ``study report DIR`` writes and prints for a run.

A report plugs in through a :class:`ReportSpec` in the registry (:mod:`study.reports.registry`).
Its ``write`` function takes the run folder, writes its files into it and returns a
:class:`Report`; the command prints :meth:`Report.render` (or :meth:`Report.to_dict` with
``--json``) and lists :attr:`Report.files`. Which report a run gets: the one its protocol names
(``report: NAME``), else one registered for the protocol's study name, else one registered for
its task, else the generic report (:mod:`study.reports.generic`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, Sequence, runtime_checkable

__all__ = ["Report", "ReportSpec", "report_declaration_problems"]


@runtime_checkable
class Report(Protocol):
    """What a report's ``write`` returns (structural type)."""

    files: Sequence[Path]
    """The files written into the run folder, in order."""
    results: Sequence[Any]
    """The analyses behind it (:class:`~study.stats.anova.AnovaResult`), for warnings."""

    def render(self) -> Any:
        """The report for the terminal (a rich renderable or text)."""

    def to_dict(self) -> dict[str, Any]:
        """The report as JSON-serialisable data."""


@dataclass(frozen=True)
class ReportSpec:
    """A report in the registry.

    Attributes
    ----------
    name : str
        What a protocol's ``report`` key says.
    write : str
        ``"module:function"``; ``function(folder: Path) -> Report``.
    studies : tuple of str
        Protocol ``study`` names it is the report of (when the protocol names none).
    tasks : tuple of str
        Tasks it is the report of (when neither the protocol nor its study name one).
    description : str
        One line for listings.
    """

    name: str
    write: str
    studies: tuple[str, ...] = ()
    tasks: tuple[str, ...] = ()
    description: str = ""


def report_declaration_problems(spec: Any) -> list[str]:
    """What is wrong with a report's record as declared (no import, no run): the registry refuses
    a plug-in with any of these problems, and :func:`study.reports.check.check_report` starts
    from them."""
    if not isinstance(spec, ReportSpec):
        return [f"a report's record is a ReportSpec, found {type(spec).__name__}"]
    if not isinstance(spec.write, str) or ":" not in spec.write:
        return [f"write is not an import string 'module:function', found {spec.write!r}"]
    return []
