"""The report of any run: its design, what ran, which trials diverged, and the protocol's
analysis (each method's tables and figures: the ANOVA's by default).

Written into the run folder as ``report.md`` (with each method's files, the ANOVA's
``anova_table.{md,tex,csv}`` and ``figures/``, when the protocol has an analysis section);
printed as rich tables.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
from rich.console import Group, RenderableType
from rich.table import Table
from rich.text import Text

from study.errors import RunFolderError
from study.protocol.load import load_spec
from study.protocol.model import ProtocolSpec
from study.run.folder import PROTOCOL_FILE, load_trials
from study.stats.contract import Analysis

__all__ = ["GenericReport", "build_generic_report", "write_generic_report", "REPORT_FILE"]

REPORT_FILE = "report.md"
"""The report's Markdown file in the run folder."""


@dataclass(frozen=True, eq=False)
class GenericReport:
    """A run's design, counts, unstable trials and analyses.

    Attributes
    ----------
    folder : pathlib.Path
        The run folder.
    spec : ProtocolSpec
        Its protocol (``protocol.yaml``).
    trials : pandas.DataFrame
        Every row of ``trials.csv`` (reference trials included).
    analysis : Analysis
        The protocol's analysis, method by method (none without an analysis section).
    files : tuple of pathlib.Path
        The files written (none before :func:`write_generic_report`).
    """

    folder: Path
    spec: ProtocolSpec
    trials: pd.DataFrame
    analysis: Analysis = field(default_factory=lambda: Analysis(()))
    files: tuple[Path, ...] = field(default=())

    @property
    def results(self) -> tuple[Any, ...]:
        """Every result of the analysis, method after method (their warnings are the run's)."""
        return self.analysis.every_result()

    def status_counts(self) -> dict[str, int]:
        """Trials per status (``ok``, ``unstable``, ``time_limit``, ...), in order of first
        appearance."""
        return {str(k): int(v) for k, v in self.trials["status"].value_counts(sort=False).items()}

    def unstable(self) -> pd.DataFrame:
        """The trials whose simulation diverged: participant, session, trial, condition."""
        rows = self.trials[self.trials["status"] == "unstable"]
        return rows[["participant", "session", "trial", "condition"]].reset_index(drop=True)

    def verdicts(self) -> dict[str, int] | None:
        """Trials the task judged unstable and marginal beyond divergence (its
        :attr:`~study.tasks.contract.TaskSpec.verdict` measures, e.g. a collision's verdict of
        :mod:`study.stability.verdict`), or None for a task without a verdict."""
        from study.tasks.registry import task_specs

        task = task_specs().get(str(self.spec.task.get("type")))
        if task is None or task.verdict is None or not set(task.verdict) <= set(self.trials):
            return None
        return task.judged(self.trials.to_dict(orient="records"))

    def design(self) -> dict[str, Any]:
        """Factors with their levels, repetitions and participants."""
        spec = self.spec
        return {"study": spec.study, "task": spec.task.get("type"),
                "participants": spec.participants.count, "repetitions": spec.repetitions,
                "factors": {name: list(f.levels) for name, f in spec.factors.items()}}

    def render(self) -> RenderableType:
        """The report for the terminal."""
        design = self.design()
        head = Table(title=f"{design['study']}: {design['task']}, {design['participants']} "
                           f"participants, {design['repetitions']} repetitions",
                     title_justify="left")
        head.add_column("factor")
        head.add_column("levels")
        for name, levels in design["factors"].items():
            head.add_row(name, ", ".join(levels))
        counts = Table(title="trials by status", title_justify="left")
        counts.add_column("status")
        counts.add_column("trials", justify="right")
        for status, n in self.status_counts().items():
            counts.add_row(status, str(n))
        parts: list[RenderableType] = [head, counts]
        verdicts = self.verdicts()
        if verdicts is not None:
            parts.append(Text(f"judged by the task (study.stability.verdict): "
                              f"{verdicts['unstable']} unstable, {verdicts['marginal']} "
                              "marginal"))
        unstable = self.unstable()
        if len(unstable):
            parts.append(Text("unstable: " + ", ".join(
                f"{r.participant} trial {r.trial} ({r.condition})"
                for r in unstable.itertuples())))
        if self.analysis.methods:
            from study.run.analysis import terminal_view

            parts += terminal_view(self.analysis)
        else:
            parts.append(Text("no analysis section: no ANOVA"))
        return Group(*parts)

    def to_markdown(self, sections: Sequence[tuple[str, str]], figures: Sequence[str]) -> str:
        """``report.md``: design, counts, unstable trials, the analysis methods' sections
        (title, Markdown body) and figure links."""
        design = self.design()
        lines = [f"# {design['study']}", "",
                 f"Task `{design['task']}`, {design['participants']} participants, "
                 f"{design['repetitions']} repetitions.", "", "| factor | levels |", "|---|---|"]
        lines += [f"| {name} | {', '.join(levels)} |" for name, levels in design["factors"].items()]
        lines += ["", "| status | trials |", "|---|---:|"]
        lines += [f"| {status} | {n} |" for status, n in self.status_counts().items()]
        unstable = self.unstable()
        verdicts = self.verdicts()
        if verdicts is not None:
            lines += ["", f"Judged by the task (`study.stability.verdict`): "
                          f"{verdicts['unstable']} unstable, {verdicts['marginal']} marginal."]
        lines += ["", f"Diverged (unstable) trials: {len(unstable)}."]
        lines += [f"- {r.participant}, trial {r.trial} ({r.condition})"
                  for r in unstable.itertuples()]
        for title, body in sections:
            lines += ["", f"## {title}", "", body.rstrip()]
        if figures:
            lines += ["", "## Figures", ""] + [f"![{Path(f).stem}]({f})" for f in figures]
        return "\n".join(lines) + "\n"

    def to_dict(self) -> dict[str, Any]:
        """The report as JSON-serialisable data."""
        return {"report": "generic", "design": self.design(), "status": self.status_counts(),
                "unstable": self.unstable().to_dict(orient="records"),
                "verdicts": self.verdicts(),
                "anova": self.analysis.to_json(),
                "files": [str(f) for f in self.files]}


def build_generic_report(folder: Path) -> GenericReport:
    """Read a run folder and run the protocol's analysis (if it has one).

    Raises
    ------
    RunFolderError
        If the folder lacks ``protocol.yaml`` or ``trials.csv``.
    DataError
        As for :func:`study.run.analysis.analyze_run`.
    """
    from study.run.analysis import run_analysis

    folder = Path(folder)
    protocol_file = folder / PROTOCOL_FILE
    if not protocol_file.is_file():
        raise RunFolderError(f"{folder}: no {PROTOCOL_FILE} (is it a run folder?)")
    spec, _ = load_spec(protocol_file)
    trials = load_trials(folder, kinds=None)
    # the generic report describes any run, an unfinished one too (its analysis warns of it)
    analysis = (run_analysis(folder, allow_incomplete=True) if spec.analysis is not None
                else Analysis(()))
    return GenericReport(folder, spec, trials, analysis)


def write_generic_report(folder: Path) -> GenericReport:
    """Build the report and write ``report.md`` (and the analysis methods' tables and figures)
    into the run folder; existing files of the same names are overwritten."""
    from study.run.analysis import markdown_sections, write_analysis_files

    report = build_generic_report(folder)
    folder = report.folder
    written = write_analysis_files(report.analysis, folder)
    figures = [p for p in written if p.suffix in (".png", ".svg")]
    markdown = folder / REPORT_FILE
    markdown.write_text(report.to_markdown(markdown_sections(report.analysis),
                                           [str(p.relative_to(folder)) for p in figures]),
                        encoding="utf-8", newline="\n")
    return GenericReport(folder, report.spec, report.trials, report.analysis,
                         (markdown, *written))
