"""The report of a friction-study run: Tables 2 and 3 beside the published ones, for the
terminal (:func:`render_report`), Markdown (:func:`report_markdown`) and JSON
(:func:`report_dict`); :func:`write_report` writes ``report.md``, ``figure8.png`` and
``figure9.png`` into the run folder. The tables are computed in
:mod:`~study.studies.friction_compensation.tables`, the figures drawn in
:mod:`~study.studies.friction_compensation.figures`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
from rich.console import Group, RenderableType
from rich.table import Table
from rich.text import Text

from study.reports.markdown import md_escape, pipe_table
from study.run.analysis import analyze_run
from study.run.folder import TRIALS_FILE, load_trials
from study.stats.anova import AnovaResult
from study.stats.publish import format_f, format_p_value
from study.stats.tables import ALPHA
from study.studies.friction_compensation.figures import figure8, figure9
from study.studies.friction_compensation.published import (AXES, COMPONENT_LABELS, COMPONENTS,
                                                          DV_LABELS, EFFECTS, PAPER,
                                                          PAPER_CONDITION, PAPER_DF,
                                                          PAPER_TABLE3_TEXT, effect_label)
from study.studies.friction_compensation.tables import (check_friction_trials, has_window,
                                                       predominant, significant_effects, table2,
                                                       table3)

__all__ = ["REPORT_FILES", "FrictionReport", "build_report", "render_report", "report_dict",
           "report_markdown", "write", "write_report"]

REPORT_FILES: tuple[str, ...] = ("report.md", "figure8.png", "figure9.png")
"""Files :func:`write_report` writes into the run folder, in the order it returns them."""




# --------------------------------------------------------------------------- rendering


def _n(value: float) -> str:
    return "n/a" if math.isnan(value) else f"{value:.4f}"


def _df_text(t3: pd.DataFrame, effect: str) -> str:
    pairs = dict.fromkeys((int(t3.loc[dv, (effect, "df1")]), int(t3.loc[dv, (effect, "df2")]))
                          for dv in t3.index)
    return " / ".join(f"{a}, {b}" for a, b in pairs)


def _summary_lines(t3: pd.DataFrame) -> list[str]:
    alpha = float(t3.attrs.get("alpha", ALPHA))
    lines = []
    for dv, found in significant_effects(t3).items():
        sim = ", ".join(map(effect_label, found["simulated"])) or "none"
        paper = ", ".join(map(effect_label, found["paper"])) or "none"
        if found["simulated"] == found["paper"]:
            verdict = "the same effects"
        else:
            extra = [e for e in found["simulated"] if e not in found["paper"]]
            lost = [e for e in found["paper"] if e not in found["simulated"]]
            parts = ([f"also finds {', '.join(map(effect_label, extra))}"] if extra else []) + \
                    ([f"misses {', '.join(map(effect_label, lost))}"] if lost else [])
            verdict = "the simulation " + " and ".join(parts)
        lines.append(f"{DV_LABELS.get(dv, dv)}: significant (p < {alpha:g}) in the simulation: "
                     f"{sim}; in the paper: {paper} ({verdict}).")
    return lines


def _table2_title(t2: pd.DataFrame) -> str:
    return ("Table 2. Mean distance between the HI control force and its components "
            f"({t2.attrs.get('unit', 'N')}), {t2.attrs.get('window_text', 'movement and hold')}")


def _table2_caption(t2: pd.DataFrame) -> str:
    window = t2.attrs.get("window_text", "movement and hold")
    paper = (WINDOW_REASON if t2.attrs.get("window") == "movement" else
             "over the movement; this whole-trial table adds the hold after it")
    return (f"Condition {t2.attrs.get('condition', PAPER_CONDITION)}: per trial the mean of "
            f"|F_HI - component| over its samples ({window}), "
            f"then the mean (SD) over {t2.attrs.get('n_trials', '?')} ok virtual trials of "
            f"{t2.attrs.get('n_participants', '?')} participants; paper: Table 2 ({paper}). "
            "The smallest distance of each axis (the predominant component) is in bold.")


WINDOW_REASON = ("004 computes it, as its Fig. 8, on the forces during the task's movement, "
                 "to weigh the compensation forces against the simulation's; the compensations "
                 "act only while the object moves")
"""Why Table 2 is scored over the movement by default (004, Sect. 4.1: Table 2 is "for the
same condition" as Fig. 8, "the evolution of the HI control effort and its components during
a task"; it shows "the compensation forces were of significant amplitude with regard to the
simulation forces")."""


def _tables2(t2: pd.DataFrame | Sequence[pd.DataFrame]) -> list[pd.DataFrame]:
    return [t2] if isinstance(t2, pd.DataFrame) else list(t2)


def _rich_table2(t2: pd.DataFrame) -> Table:
    table = Table(title=_table2_title(t2), caption=_table2_caption(t2))
    table.add_column("Component", no_wrap=True)
    for axis in AXES:
        table.add_column(f"{axis.upper()} simulated", justify="right")
        table.add_column(f"{axis.upper()} paper", justify="right")
    sim_best, paper_best = predominant(t2, "simulated"), predominant(t2, "paper")
    for component in COMPONENTS:
        cells: list[Text | str] = [COMPONENT_LABELS[component]]
        for axis in AXES:
            mean, sd = (float(t2.loc[component, (axis, s)]) for s in ("simulated", "sd"))
            text = _n(mean) + ("" if math.isnan(sd) else f" ± {sd:.4f}")
            cells.append(Text(text, style="bold" if sim_best[axis] == component else ""))
            cells.append(Text(_n(float(t2.loc[component, (axis, "paper")])),
                              style="bold" if paper_best[axis] == component else ""))
        table.add_row(*cells)
    return table


def _table3_note(t3: pd.DataFrame) -> str:
    counts = sorted(set(t3.attrs.get("n_subjects", {}).values()))
    n = "-".join(map(str, counts)) if counts else "?"
    dfs = sorted({_df_text(t3, e) for e in EFFECTS})
    return (f"Simulated: repeated-measures ANOVA of the cell means, n = {n} participants, "
            f"df of every F ({'; '.join(dfs)}); paper: Table 3 (df not printed, "
            f"({PAPER_DF[0]}, {PAPER_DF[1]}) with its 10 subjects). Significant effects "
            f"(p < {float(t3.attrs.get('alpha', ALPHA)):g}) are in bold and followed by a *.")


def render_report(t2: pd.DataFrame | Sequence[pd.DataFrame],
                  t3: pd.DataFrame) -> RenderableType:
    """Both tables for the terminal, with the paper's values beside the simulated ones.

    Parameters
    ----------
    t2 : pandas.DataFrame or sequence of them
        Table 2 from :func:`table2`, or one per window.
    t3 : pandas.DataFrame
        Table 3 from :func:`table3`.

    Returns
    -------
    rich.console.RenderableType
        A group of each Table 2 (rows components; per axis the simulated mean ± SD and the
        paper's value, the predominant component of each axis in bold), Table 3 (rows
        effects in the paper's order; df, then per dependent variable simulated F and p and
        the paper's F and p, significant F in bold with ``*``) and one line per dependent
        variable on which effects are significant in the simulation and in the paper.
    """
    firsts: list[RenderableType] = []
    for one in _tables2(t2):
        firsts += [_rich_table2(one), Text("")]

    alpha = float(t3.attrs.get("alpha", ALPHA))
    second = Table(title="Table 3. Repeated-measures ANOVA on Realism and Perceived Load",
                   caption=_table3_note(t3))
    second.add_column("Effect", no_wrap=True)
    second.add_column("df", justify="right", no_wrap=True)
    for dv in t3.index:
        label = DV_LABELS.get(str(dv), str(dv))
        for header in ("F", "p", "paper F", "paper p"):
            second.add_column(f"{label} {header}", justify="right")
    for effect in EFFECTS:
        cells = [effect_label(effect), _df_text(t3, effect)]
        for dv in t3.index:
            f, p = float(t3.loc[dv, (effect, "F")]), float(t3.loc[dv, (effect, "p")])
            cells.append(_f_cell(format_f(f), p < alpha))
            cells.append(format_p_value(p, alpha))
            paper_f, paper_p = _paper_text(str(dv), effect, t3)
            cells.append(_f_cell(paper_f, float(t3.loc[dv, (effect, "paper_p")]) < alpha))
            cells.append(paper_p)
        second.add_row(*cells)
    return Group(Text(f"Published values: {PAPER}."), Text(""), *firsts, second,
                 Text(""),
                 *(Text(line) for line in _summary_lines(t3)))


def _f_cell(text: str, significant: bool) -> Text:
    return Text(text + "*", style="bold") if significant else Text(text)


def _paper_text(dv: str, effect: str, t3: pd.DataFrame) -> tuple[str, str]:
    """The published F and p as printed (as formatted numbers if the dv is not the paper's)."""
    if dv in PAPER_TABLE3_TEXT:
        return PAPER_TABLE3_TEXT[dv][effect]
    return (format_f(float(t3.loc[dv, (effect, "paper_F")])),
            format_p_value(float(t3.loc[dv, (effect, "paper_p")])))


def report_markdown(t2: pd.DataFrame | Sequence[pd.DataFrame], t3: pd.DataFrame, *,
                    figures: Sequence[str] = ()) -> str:
    """Both tables as a Markdown document, with the paper's values beside the simulated ones.

    Parameters
    ----------
    t2 : pandas.DataFrame or sequence of them
        Table 2 from :func:`table2`, or one per window.
    t3 : pandas.DataFrame
        Table 3 from :func:`table3`.
    figures : sequence of str, optional
        File names of figures to link at the end (relative to the document).

    Returns
    -------
    str
        A title, each Table 2 as a pipe table (rows components; per axis simulated mean, SD
        and the paper's value; bold: the predominant component of each axis), Table 3 in the
        paper's layout (one column pair F, p per effect; rows simulated then paper for each
        dependent variable; significant F as ``**5.25**\\*``), its note with the degrees of
        freedom, one line per dependent variable on the significant effects, and the
        figures. Ends with a newline.
    """
    lines = ["# Friction study: simulated results beside the published ones", "",
             f"Published values: {md_escape(PAPER)}.", ""]
    for one in _tables2(t2):
        lines += [f"## {_table2_title(one)}", ""]
        header = ["Component"]
        for axis in AXES:
            header += [f"{axis.upper()} simulated", f"{axis.upper()} SD", f"{axis.upper()} paper"]
        sim_best, paper_best = predominant(one, "simulated"), predominant(one, "paper")
        rows = []
        for component in COMPONENTS:
            row = [COMPONENT_LABELS[component]]
            for axis in AXES:
                mean = _n(float(one.loc[component, (axis, "simulated")]))
                paper = _n(float(one.loc[component, (axis, "paper")]))
                row += [f"**{mean}**" if sim_best[axis] == component else mean,
                        _n(float(one.loc[component, (axis, "sd")])),
                        f"**{paper}**" if paper_best[axis] == component else paper]
            rows.append(row)
        lines += pipe_table(header, rows) + ["", f"*Note.* {md_escape(_table2_caption(one))}",
                                             ""]

    alpha = float(t3.attrs.get("alpha", ALPHA))
    lines += ["## Table 3. Repeated-measures ANOVA on Realism and Perceived Load", ""]
    header = ["Dependent variable", "Values"]
    for effect in EFFECTS:
        header += [f"{effect_label(effect)} F", f"{effect_label(effect)} p"]
    rows = []
    for dv in t3.index:
        label = DV_LABELS.get(str(dv), str(dv))
        simulated, paper = [label, "simulated"], [label, "paper"]
        for effect in EFFECTS:
            f, p = float(t3.loc[dv, (effect, "F")]), float(t3.loc[dv, (effect, "p")])
            f_text = format_f(f)
            simulated += [f"**{f_text}**\\*" if p < alpha else f_text, format_p_value(p, alpha)]
            paper_f, paper_p = _paper_text(str(dv), effect, t3)
            marked = float(t3.loc[dv, (effect, "paper_p")]) < alpha
            paper += [f"**{paper_f}**\\*" if marked else paper_f, paper_p]
        rows += [simulated, paper]
    lines += pipe_table(header, rows, left=2) + ["", f"*Note.* {md_escape(_table3_note(t3))}", ""]
    lines += [f"- {md_escape(line)}" for line in _summary_lines(t3)]
    if figures:
        lines += ["", "## Figures", ""]
        lines += [f"![{Path(name).stem}]({name})" for name in figures]
    return "\n".join(lines) + "\n"


def _json_float(value: Any) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _table2_dict(t2: pd.DataFrame) -> dict[str, Any]:
    rows = [
        {"component": component, "axis": axis,
         "simulated": _json_float(t2.loc[component, (axis, "simulated")]),
         "sd": _json_float(t2.loc[component, (axis, "sd")]),
         "n": int(t2.loc[component, (axis, "n")]),
         "paper": _json_float(t2.loc[component, (axis, "paper")])}
        for component in COMPONENTS for axis in AXES
    ]
    return {"condition": t2.attrs.get("condition"), "window": t2.attrs.get("window", "trial"),
            "n_trials": t2.attrs.get("n_trials"),
            "n_participants": t2.attrs.get("n_participants"),
            "unit": t2.attrs.get("unit", "N"), "rows": rows}


def report_dict(t2: pd.DataFrame | Sequence[pd.DataFrame],
                t3: pd.DataFrame) -> dict[str, Any]:
    """Both tables as plain, JSON-serialisable data.

    Parameters
    ----------
    t2 : pandas.DataFrame or sequence of them
        Table 2 from :func:`table2`, or one per window (the first is the default: the
        movement's, when the run has it).
    t3 : pandas.DataFrame
        Table 3 from :func:`table3`.

    Returns
    -------
    dict
        ``{"source": PAPER, "table2": {"condition", "window", "n_trials", "n_participants",
        "unit", "rows": [{"component", "axis", "simulated", "sd", "n", "paper"}, ...]},
        "table2_windows": {window: the same, ...}, "table3": {"alpha", "n_subjects",
        "rows": [{"dv", "effect", "df1", "df2", "F", "p", "paper_F", "paper_p",
        "significant", "paper_significant"}, ...]}, "significant": {dv: {"simulated": [...],
        "paper": [...]}}}``; ``table2`` is the first of ``t2``; undefined numbers are
        ``None``.
    """
    alpha = float(t3.attrs.get("alpha", ALPHA))
    tables2 = [_table2_dict(one) for one in _tables2(t2)]
    rows3 = []
    for dv in t3.index:
        for effect in EFFECTS:
            p = float(t3.loc[dv, (effect, "p")])
            paper_p = float(t3.loc[dv, (effect, "paper_p")])
            rows3.append({
                "dv": str(dv), "effect": effect,
                "df1": int(t3.loc[dv, (effect, "df1")]), "df2": int(t3.loc[dv, (effect, "df2")]),
                "F": _json_float(t3.loc[dv, (effect, "F")]), "p": _json_float(p),
                "paper_F": _json_float(t3.loc[dv, (effect, "paper_F")]),
                "paper_p": _json_float(paper_p),
                "significant": bool(p < alpha), "paper_significant": bool(paper_p < alpha),
            })
    return {
        "source": PAPER,
        "table2": tables2[0],
        "table2_windows": {one["window"]: one for one in tables2},
        "table3": {"alpha": alpha, "n_subjects": dict(t3.attrs.get("n_subjects", {})),
                   "rows": rows3},
        "significant": significant_effects(t3),
    }


# --------------------------------------------------------------------------- the report


@dataclass(frozen=True, eq=False)
class FrictionReport:
    """The analysis of a friction run and its Tables 2 and 3.

    Attributes
    ----------
    folder : pathlib.Path
        The run folder.
    trials : pandas.DataFrame
        Its ``trials.csv`` (as :func:`study.run.folder.load_trials` reads it).
    results : tuple of AnovaResult
        The protocol's analysis (:func:`study.run.analysis.analyze_run`).
    table2 : pandas.DataFrame
        :func:`table2` of condition ``C8``, over the whole trial (movement and hold).
    table2_movement : pandas.DataFrame or None
        The same over the movement only (None for a run recorded without those distances):
        when there is one, the report's default Table 2 (the first of :attr:`tables2`, and
        ``table2`` of :meth:`to_dict`).
    table3 : pandas.DataFrame
        :func:`table3` of ``results``.
    files : tuple of pathlib.Path
        The files :func:`write` wrote (none before).
    """

    folder: Path
    trials: pd.DataFrame
    results: tuple[AnovaResult, ...]
    table2: pd.DataFrame
    table2_movement: pd.DataFrame | None
    table3: pd.DataFrame
    files: tuple[Path, ...] = ()

    @property
    def tables2(self) -> list[pd.DataFrame]:
        """Table 2 of every window the run has: the movement's (the default,
        :data:`WINDOW_REASON`), then the whole trial's; the whole trial's alone for a run
        recorded without the movement's distances."""
        return ([self.table2] if self.table2_movement is None
                else [self.table2_movement, self.table2])

    def render(self) -> RenderableType:
        """Both tables for the terminal (:func:`render_report`)."""
        return render_report(self.tables2, self.table3)

    def to_markdown(self, figures: Sequence[str] = ()) -> str:
        """Both tables as Markdown (:func:`report_markdown`)."""
        return report_markdown(self.tables2, self.table3, figures=figures)

    def to_dict(self) -> dict[str, Any]:
        """Both tables as JSON-serialisable data (:func:`report_dict`)."""
        return report_dict(self.tables2, self.table3)


def build_report(folder: Path) -> FrictionReport:
    """Analyse a friction run and build its Tables 2 and 3.

    Parameters
    ----------
    folder : path
        The run folder.

    Returns
    -------
    FrictionReport
        The trials, the protocol's analysis and both tables.

    Raises
    ------
    RunFolderError
        If the folder lacks ``trials.csv`` or ``protocol.yaml``, or the protocol has no
        analysis section.
    DataError
        If ``trials.csv`` lacks a column of :data:`FRICTION_COLUMNS` (all missing ones are
        named), the analysis is not that of Table 3, or a participant lacks a cell.
    """
    folder = Path(folder)
    trials = load_trials(folder)
    check_friction_trials(trials, str(folder / TRIALS_FILE))
    results = tuple(analyze_run(folder))
    return FrictionReport(folder=folder, trials=trials, results=results,
                          table2=table2(trials),
                          table2_movement=(table2(trials, window="movement")
                                           if has_window(trials, "movement") else None),
                          table3=table3(results))


def write_report(folder: Path, *, report: FrictionReport | None = None) -> list[Path]:
    """Write a friction run's report into its folder: ``report.md``, Figs. 8 and 9.

    Parameters
    ----------
    folder : path
        The run folder.
    report : FrictionReport, optional
        Its :func:`build_report`, if already built (by default built here).

    Returns
    -------
    list of pathlib.Path
        ``folder/report.md`` (:func:`report_markdown`, linking the figures),
        ``folder/figure8.png`` (:func:`figure8`, first ``C8`` trial of the first
        participant) and ``folder/figure9.png`` (:func:`figure9`), in the order of
        :data:`REPORT_FILES`; existing files are overwritten.

    Raises
    ------
    RunFolderError, DataError, RecordingError
        As for :func:`build_report` and :func:`figure8`.
    """
    folder = Path(folder)
    report = build_report(folder) if report is None else report
    markdown, fig8, fig9 = (folder / name for name in REPORT_FILES)
    figure8(folder, path=fig8)
    figure9(report.trials, report.results, fig9)
    markdown.write_text(report.to_markdown(figures=REPORT_FILES[1:]), encoding="utf-8",
                        newline="\n")
    return [markdown, fig8, fig9]


def write(folder: Path) -> FrictionReport:
    """The report of :data:`~study.studies.friction_compensation.REPORT`: build it and write
    its files (:func:`build_report`, :func:`write_report`)."""
    report = build_report(folder)
    files = write_report(folder, report=report)
    return dataclasses.replace(report, files=tuple(files))
