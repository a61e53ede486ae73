"""Tables 2 and 3 and Figs. 8 and 9 of the friction study, simulated beside the published ones.

The friction study pilots the experiment of *Model Based Compensation for Low Mass Objects
Haptic Manipulation in Virtual Environments* (``004_c3ba82d0c61c859a.txt``): ten subjects move
a 0.47 kg object over an 8 cm cylinder with a 6-DOF haptic interface (HI) whose viscous-friction
compensation on each of the first three axes is off or on (``mu1``, ``mu2``, ``mu3``; the eight
conditions ``C1`` .. ``C8`` of its Table 1, ``C8`` with all three on), twice each, every virtual
trial after a reference trial with the real object. This module puts a run folder of that
study next to the paper:

* :func:`table2`: mean distance between the HI control force and each of its components
  (damping compensation, inertia compensation, force on the virtual object) per axis, for one
  condition, beside :data:`PAPER_TABLE2`;
* :func:`table3`: the 3-way repeated-measures ANOVA of realism and perceived load, beside
  :data:`PAPER_TABLE3`;
* :func:`figure8`: the HI control force and its components over one trial, per axis;
* :func:`figure9`: the main effect of ``mu1`` on perceived load and the ``mu1 x mu2``
  interaction on realism;
* :func:`render_report`, :func:`report_markdown`, :func:`report_dict`: both tables for the
  terminal, Markdown and JSON; :func:`write_report` writes ``report.md``, ``figure8.png`` and
  ``figure9.png`` into the run folder.

Published values
----------------
Every number of Tables 2 and 3 is transcribed exactly as printed, once, in ``published.json``
beside this module (read by :mod:`~study.studies.friction_compensation.published`). Notes on the text:

* Table 3 prints no degrees of freedom. With ten subjects and two-level factors every effect
  has ``(1, 9)`` (:data:`PAPER_DF`), and every printed p is, to its printed precision, the
  upper tail under F(1, 9) of an F that rounds to the printed F, except one: perceived load,
  ``mu2``, prints ``F = 0.008, p = 0.936``, while F(1, 9) gives p = 0.929 to 0.933 for any F
  that rounds to 0.008 (p = 0.936 needs F = 0.0068, which would print as 0.007). Either cell
  may be a misprint or a misreading of the scan; both are kept as printed.
* Table 3 bolds and stars the F of the significant effects (realism: ``mu2``, ``mu1 x mu2``;
  perceived load: ``mu1``), which are exactly those with a printed p below 0.05.
* Table 2's caption says "Significant effects are in bold", apparently carried over from
  Table 3: no test is reported for it, and the bold cells (damping X and Y, object Z) are the
  smallest distance of each axis, i.e. the predominant component, as the text around it
  explains ("the closer the mean distance is to zero, the more the component is important").
  :data:`PAPER_TABLE2_PREDOMINANT` records them.
* The paper does not define the distance beyond "mean distance"; the run's measures
  ``dist_{component}_{axis}`` hold the simulated one (per trial, N) and :func:`table2` averages
  them over trials.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
from rich.console import Group, RenderableType
from rich.table import Table
from rich.text import Text

from study.errors import DataError, RunFolderError
from study.stats.anova import AnovaResult
from study.stats.publish import format_f, format_p_value
from study.analysis import analysed_values, analyze_run, cell_means
from study.run_folder import TRIALS_FILE, load_trials
from study.studies.friction_compensation.published import published
from study.stats.tables import ALPHA

__all__ = [
    "AXES",
    "COMPONENTS",
    "DVS",
    "EFFECTS",
    "FACTORS",
    "FRICTION_COLUMNS",
    "PAPER",
    "PAPER_CONDITION",
    "PAPER_DF",
    "PAPER_SIGNIFICANT",
    "PAPER_TABLE2",
    "PAPER_TABLE2_PREDOMINANT",
    "PAPER_TABLE3",
    "PAPER_TABLE3_TEXT",
    "REPORT_FILES",
    "STATE_TOPIC",
    "FrictionReport",
    "build_report",
    "check_friction_trials",
    "figure8",
    "figure9",
    "render_report",
    "report_dict",
    "report_markdown",
    "significant_effects",
    "table2",
    "table3",
    "write",
    "write_report",
]

# --------------------------------------------------------------------------- the paper

_PUBLISHED = published()

PAPER: str = _PUBLISHED["source"]
"""The paper whose Tables 2 and 3 and Figs. 8 and 9 this module reproduces."""

COMPONENTS: tuple[str, ...] = ("damping", "inertia", "object")
"""Components of the HI control force, in the row order of Table 2: damping (viscous-friction)
compensation, inertia compensation, force on the virtual object."""

AXES: tuple[str, ...] = ("x", "y", "z")
"""Handle axes, in the column order of Table 2."""

FACTORS: tuple[str, ...] = ("mu1", "mu2", "mu3")
"""Within-subject factors: friction compensation on HI axis 1, 2, 3 (levels ``off``, ``on``)."""

EFFECTS: tuple[str, ...] = ("mu1", "mu2", "mu3", "mu1:mu2", "mu1:mu3", "mu2:mu3", "mu1:mu2:mu3")
"""Effects in the column order of Table 3 (also the order of
:func:`study.stats.anova.rm_anova` with ``within=FACTORS``)."""

DVS: tuple[str, ...] = ("realism", "perceived_load")
"""Dependent variables in the row order of Table 3 (``trials.csv`` columns, Likert 1-7)."""

PAPER_CONDITION: str = _PUBLISHED["table2"]["condition"]
"""Condition of Table 2 and Fig. 8: condition 8 of Table 1, compensation on all three axes."""

_COMPONENT_LABELS = {"damping": "Damping compensation", "inertia": "Inertia compensation",
                     "object": "Force on the virtual object"}
_AXIS_LABELS = {"x": "X-Axis", "y": "Y-Axis", "z": "Z-Axis"}
_DV_LABELS = {"realism": "Realism", "perceived_load": "Perceived Load"}
_FACTOR_LABELS = {"mu1": "μ1", "mu2": "μ2", "mu3": "μ3"}
_LEVEL_ORDER = ("off", "on")

PAPER_TABLE2: dict[str, dict[str, float]] = _PUBLISHED["table2"]["distance_n"]
"""Table 2 of :data:`PAPER`: mean distance (N) between the HI control force and each
component (``PAPER_TABLE2[component][axis]``), condition 8. Printed with four decimals."""

PAPER_TABLE2_PREDOMINANT: dict[str, str] = _PUBLISHED["table2"]["bold"]
"""The bold cell of each axis of Table 2: the component with the smallest distance."""

PAPER_TABLE3_TEXT: dict[str, dict[str, tuple[str, str]]] = {
    dv: {effect: (f, p) for effect, (f, p) in cells.items()}
    for dv, cells in _PUBLISHED["table3"]["cells"].items()
}
"""Table 3 of :data:`PAPER` as printed: ``PAPER_TABLE3_TEXT[dv][effect] == (F, p)`` (text,
significance marks left out). See the module notes on perceived load, ``mu2``."""

PAPER_TABLE3: dict[str, dict[str, tuple[float, float]]] = {
    dv: {effect: (float(f), float(p)) for effect, (f, p) in cells.items()}
    for dv, cells in PAPER_TABLE3_TEXT.items()
}
"""Table 3 of :data:`PAPER` as numbers: ``PAPER_TABLE3[dv][effect] == (F, p)``."""

PAPER_SIGNIFICANT: dict[str, tuple[str, ...]] = {
    dv: tuple(effects) for dv, effects in _PUBLISHED["table3"]["significant"].items()}
"""Effects Table 3 marks significant (bold F followed by ``*``; p < 0.05)."""

PAPER_DF: tuple[int, int] = tuple(_PUBLISHED["table3"]["df"])  # type: ignore[assignment]
"""Degrees of freedom of every F of Table 3: not printed; implied by 10 subjects and
two-level factors (and consistent with the printed F and p, see the module notes)."""

STATE_TOPIC = "/arm/state"
"""Recording topic with the per-sample force components of the HI (N) read by
:func:`figure8`."""

FRICTION_COLUMNS: tuple[str, ...] = (
    "participant", "session", "trial", "condition", "status", *FACTORS, *DVS,
    *(f"dist_{component}_{axis}" for component in COMPONENTS for axis in AXES),
)
"""Columns of ``trials.csv`` the report needs (``kind``, when present, tells the reference
trials with the real object, ``real``, from the trials of the conditions, ``virtual``)."""

REPORT_FILES: tuple[str, ...] = ("report.md", "figure8.png", "figure9.png")
"""Files :func:`write_report` writes into the run folder, in the order it returns them."""

_TABLE2_STATISTICS = ("simulated", "sd", "n", "paper")
_TABLE3_STATISTICS = ("F", "p", "df1", "df2", "paper_F", "paper_p")
_FORCES = ("total", *COMPONENTS)
_FIELD_PART = {"total": "hi", "damping": "damping", "inertia": "inertia", "object": "coupling"}
"""Recorded field of each force of Fig. 8: ``force_{part}_{axis}_n`` on :data:`STATE_TOPIC`
(F_HI is ``force_hi``; the force on the virtual object is the coupling force)."""


def _force_field(part: str, axis: str) -> str:
    return f"force_{_FIELD_PART[part]}_{axis}_n"
_DPI = 150


# --------------------------------------------------------------------------- checks


def check_friction_trials(trials: pd.DataFrame, where: str = "trials.csv") -> None:
    """Check that a trial table is one of the friction study.

    Parameters
    ----------
    trials : pandas.DataFrame
        A run's ``trials.csv``.
    where : str, optional
        What to call the table in the message.

    Raises
    ------
    DataError
        Naming every column of :data:`FRICTION_COLUMNS` that the table lacks.
    """
    missing = [column for column in FRICTION_COLUMNS if column not in trials.columns]
    if missing:
        raise DataError(
            f"{where}: not a run of the friction study: missing column(s) "
            f"{', '.join(missing)} (the report needs {', '.join(FRICTION_COLUMNS)})"
        )


def _virtual(trials: pd.DataFrame) -> pd.DataFrame:
    """The trials of the conditions: reference trials with the real object left out."""
    if "kind" in trials.columns:
        trials = trials[trials["kind"].astype(str) == "virtual"]
    return trials


# --------------------------------------------------------------------------- Table 2


def table2(trials: pd.DataFrame, condition: str = PAPER_CONDITION) -> pd.DataFrame:
    """Table 2: mean distance between the HI control force and each component, per axis.

    Parameters
    ----------
    trials : pandas.DataFrame
        A friction run's ``trials.csv`` (as from :func:`study.run_folder.load_trials`).
        Only trials of ``condition`` of kind ``virtual`` (every row if there is no ``kind``
        column) with status ``ok`` are used.
    condition : str, optional
        Condition label, ``"C8"`` (the paper's condition 8) by default.

    Returns
    -------
    pandas.DataFrame
        Index: :data:`COMPONENTS` (name ``"component"``). Columns: a
        ``(axis, statistic)`` MultiIndex, axes :data:`AXES` and statistics ``simulated``
        (mean over trials of ``dist_{component}_{axis}``, N), ``sd`` (standard deviation over
        trials, ``ddof=1``, N), ``n`` (trials) and ``paper`` (:data:`PAPER_TABLE2`, N).
        ``attrs``: ``condition``, ``n_trials`` and ``n_participants`` (trials and
        participants with at least one value), ``unit`` (``"N"``).

    Raises
    ------
    DataError
        If a column is missing, or no ``ok`` trial of ``condition`` has a distance.
    """
    check_friction_trials(trials)
    virtual = _virtual(trials)
    rows = virtual[virtual["condition"].astype(str) == str(condition)]
    if rows.empty:
        present = sorted(map(str, pd.unique(virtual["condition"].dropna())))
        raise DataError(f"trials.csv: no trial of condition {condition!r} (conditions: "
                        f"{', '.join(present) or 'none'})")
    columns = [f"dist_{c}_{a}" for c in COMPONENTS for a in AXES]
    values = pd.DataFrame({column: analysed_values(rows, column) for column in columns})
    used = values.notna().any(axis=1)
    if not used.any():
        raise DataError(f"trials.csv: no trial of condition {condition!r} with status ok and "
                        "a distance")
    out = pd.DataFrame(
        index=pd.Index(list(COMPONENTS), name="component"),
        columns=pd.MultiIndex.from_product([list(AXES), list(_TABLE2_STATISTICS)],
                                           names=["axis", "statistic"]),
        dtype=float,
    )
    for component in COMPONENTS:
        for axis in AXES:
            column = values[f"dist_{component}_{axis}"].dropna()
            out.loc[component, (axis, "simulated")] = float(column.mean())
            out.loc[component, (axis, "sd")] = float(column.std(ddof=1)) if len(column) > 1 \
                else math.nan
            out.loc[component, (axis, "n")] = float(len(column))
            out.loc[component, (axis, "paper")] = PAPER_TABLE2[component][axis]
    out.attrs.update(
        condition=str(condition),
        n_trials=int(used.sum()),
        n_participants=int(rows.loc[used, "participant"].nunique()),
        unit="N",
    )
    return out


def _predominant(t2: pd.DataFrame, statistic: str) -> dict[str, str | None]:
    """Per axis, the component with the smallest distance (None if all are NaN)."""
    out: dict[str, str | None] = {}
    for axis in AXES:
        column = t2[(axis, statistic)].astype(float)
        out[axis] = None if column.isna().all() else str(column.idxmin())
    return out


# --------------------------------------------------------------------------- Table 3


def _by_dv(results: Sequence[AnovaResult]) -> dict[str, AnovaResult]:
    """The analyses of :data:`DVS`, checked to be over :data:`FACTORS`."""
    by_dv = {r.dv: r for r in results}
    missing = [dv for dv in DVS if dv not in by_dv]
    if missing:
        raise DataError(
            f"the run's analysis has no {', '.join(missing)} (it analyses "
            f"{', '.join(by_dv) or 'nothing'}); Table 3 needs {', '.join(DVS)} over "
            f"{', '.join(FACTORS)}"
        )
    for dv in DVS:
        if set(by_dv[dv].within) != set(FACTORS) or len(by_dv[dv].within) != len(FACTORS):
            raise DataError(
                f"{dv}: analysed over {', '.join(by_dv[dv].within)}; Table 3 needs exactly "
                f"{', '.join(FACTORS)}"
            )
    return by_dv


def _canonical(effect: str) -> str:
    """``"mu2:mu1"`` -> ``"mu1:mu2"``: factors in the order of :data:`FACTORS`."""
    names = effect.split(":")
    return ":".join(sorted(names, key=lambda n: FACTORS.index(n) if n in FACTORS else len(FACTORS)))


def table3(results: Sequence[AnovaResult]) -> pd.DataFrame:
    """Table 3: repeated-measures ANOVA on realism and perceived load, beside the paper's.

    Parameters
    ----------
    results : sequence of AnovaResult
        The run's analyses (as from :func:`study.analysis.analyze_run`); those of
        ``realism`` and ``perceived_load`` over ``mu1``, ``mu2``, ``mu3`` are used, others
        ignored.

    Returns
    -------
    pandas.DataFrame
        Index: :data:`DVS` (name ``"dv"``). Columns: an ``(effect, statistic)``
        MultiIndex, effects :data:`EFFECTS` in the paper's order and statistics ``F``, ``p``
        (simulated), ``df1``, ``df2`` (int) and ``paper_F``, ``paper_p``
        (:data:`PAPER_TABLE3`). ``attrs``: ``alpha`` (0.05) and ``n_subjects``
        (dv -> subjects analysed).

    Raises
    ------
    DataError
        If an analysis is missing, is not over exactly ``mu1``, ``mu2``, ``mu3``, or lacks
        an effect.
    """
    by_dv = _by_dv(results)
    columns = pd.MultiIndex.from_product([list(EFFECTS), list(_TABLE3_STATISTICS)],
                                         names=["effect", "statistic"])
    out = pd.DataFrame(index=pd.Index(list(DVS), name="dv"), columns=columns, dtype=float)
    for dv in DVS:
        effects = {_canonical(e.effect): e for e in by_dv[dv].effects}
        for name in EFFECTS:
            if name not in effects:
                raise DataError(f"{dv}: the analysis has no effect {name}")
            e = effects[name]
            paper_f, paper_p = PAPER_TABLE3[dv][name]
            for stat, value in zip(_TABLE3_STATISTICS, (e.F, e.p, e.df1, e.df2, paper_f, paper_p)):
                out.loc[dv, (name, stat)] = float(value)
    for name in EFFECTS:
        for stat in ("df1", "df2"):
            out[(name, stat)] = out[(name, stat)].astype("int64")
    out.attrs.update(alpha=ALPHA, n_subjects={dv: int(by_dv[dv].n_subjects) for dv in DVS})
    return out


def significant_effects(t3: pd.DataFrame,
                        alpha: float | None = None) -> dict[str, dict[str, list[str]]]:
    """Effects significant in the simulation and in the paper, per dependent variable.

    Parameters
    ----------
    t3 : pandas.DataFrame
        A table from :func:`table3`.
    alpha : float, optional
        Significance level; ``t3.attrs["alpha"]`` (0.05) by default.

    Returns
    -------
    dict
        ``{dv: {"simulated": [effect, ...], "paper": [effect, ...]}}``, effects in the order
        of :data:`EFFECTS` with ``p < alpha`` (the paper's printed p).
    """
    alpha = float(t3.attrs.get("alpha", ALPHA) if alpha is None else alpha)
    return {
        str(dv): {
            "simulated": [e for e in EFFECTS if float(t3.loc[dv, (e, "p")]) < alpha],
            "paper": [e for e in EFFECTS if float(t3.loc[dv, (e, "paper_p")]) < alpha],
        }
        for dv in t3.index
    }


# --------------------------------------------------------------------------- rendering


def _label(effect: str) -> str:
    """``"mu1:mu2"`` -> ``"μ1 × μ2"``."""
    return " × ".join(_FACTOR_LABELS.get(n, n) for n in effect.split(":"))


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
        sim = ", ".join(map(_label, found["simulated"])) or "none"
        paper = ", ".join(map(_label, found["paper"])) or "none"
        if found["simulated"] == found["paper"]:
            verdict = "the same effects"
        else:
            extra = [e for e in found["simulated"] if e not in found["paper"]]
            lost = [e for e in found["paper"] if e not in found["simulated"]]
            parts = ([f"also finds {', '.join(map(_label, extra))}"] if extra else []) + \
                    ([f"misses {', '.join(map(_label, lost))}"] if lost else [])
            verdict = "the simulation " + " and ".join(parts)
        lines.append(f"{_DV_LABELS.get(dv, dv)}: significant (p < {alpha:g}) in the simulation: "
                     f"{sim}; in the paper: {paper} ({verdict}).")
    return lines


def _table2_caption(t2: pd.DataFrame) -> str:
    return (f"Condition {t2.attrs.get('condition', PAPER_CONDITION)}: mean (SD) over "
            f"{t2.attrs.get('n_trials', '?')} ok virtual trials of "
            f"{t2.attrs.get('n_participants', '?')} participants; paper: Table 2. "
            "The smallest distance of each axis (the predominant component) is in bold.")


def _table3_note(t3: pd.DataFrame) -> str:
    counts = sorted(set(t3.attrs.get("n_subjects", {}).values()))
    n = "-".join(map(str, counts)) if counts else "?"
    dfs = sorted({_df_text(t3, e) for e in EFFECTS})
    return (f"Simulated: repeated-measures ANOVA of the cell means, n = {n} participants, "
            f"df of every F ({'; '.join(dfs)}); paper: Table 3 (df not printed, "
            f"({PAPER_DF[0]}, {PAPER_DF[1]}) with its 10 subjects). Significant effects "
            f"(p < {float(t3.attrs.get('alpha', ALPHA)):g}) are in bold and followed by a *.")


def render_report(t2: pd.DataFrame, t3: pd.DataFrame) -> RenderableType:
    """Both tables for the terminal, with the paper's values beside the simulated ones.

    Parameters
    ----------
    t2, t3 : pandas.DataFrame
        Tables from :func:`table2` and :func:`table3`.

    Returns
    -------
    rich.console.RenderableType
        A group of Table 2 (rows components; per axis the simulated mean ± SD and the
        paper's value, the predominant component of each axis in bold), Table 3 (rows
        effects in the paper's order; df, then per dependent variable simulated F and p and
        the paper's F and p, significant F in bold with ``*``) and one line per dependent
        variable on which effects are significant in the simulation and in the paper.
    """
    unit = t2.attrs.get("unit", "N")
    first = Table(title="Table 2. Mean distance between the HI control force and its "
                        f"components ({unit})", caption=_table2_caption(t2))
    first.add_column("Component", no_wrap=True)
    for axis in AXES:
        first.add_column(f"{axis.upper()} simulated", justify="right")
        first.add_column(f"{axis.upper()} paper", justify="right")
    sim_best, paper_best = _predominant(t2, "simulated"), _predominant(t2, "paper")
    for component in COMPONENTS:
        cells: list[Text | str] = [_COMPONENT_LABELS[component]]
        for axis in AXES:
            mean, sd = (float(t2.loc[component, (axis, s)]) for s in ("simulated", "sd"))
            text = _n(mean) + ("" if math.isnan(sd) else f" ± {sd:.4f}")
            cells.append(Text(text, style="bold" if sim_best[axis] == component else ""))
            cells.append(Text(_n(float(t2.loc[component, (axis, "paper")])),
                              style="bold" if paper_best[axis] == component else ""))
        first.add_row(*cells)

    alpha = float(t3.attrs.get("alpha", ALPHA))
    second = Table(title="Table 3. Repeated-measures ANOVA on Realism and Perceived Load",
                   caption=_table3_note(t3))
    second.add_column("Effect", no_wrap=True)
    second.add_column("df", justify="right", no_wrap=True)
    for dv in t3.index:
        label = _DV_LABELS.get(str(dv), str(dv))
        for header in ("F", "p", "paper F", "paper p"):
            second.add_column(f"{label} {header}", justify="right")
    for effect in EFFECTS:
        cells = [_label(effect), _df_text(t3, effect)]
        for dv in t3.index:
            f, p = float(t3.loc[dv, (effect, "F")]), float(t3.loc[dv, (effect, "p")])
            cells.append(_f_cell(format_f(f), p < alpha))
            cells.append(format_p_value(p, alpha))
            paper_f, paper_p = _paper_text(str(dv), effect, t3)
            cells.append(_f_cell(paper_f, float(t3.loc[dv, (effect, "paper_p")]) < alpha))
            cells.append(paper_p)
        second.add_row(*cells)
    return Group(Text(f"Published values: {PAPER}."), Text(""), first, Text(""), second,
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


def _pipe_table(header: list[str], rows: list[list[str]], left: int = 1) -> list[str]:
    """A padded GitHub pipe table; the first ``left`` columns left-aligned, others right."""
    widths = [max(4, *(len(r[i]) for r in [header, *rows])) for i in range(len(header))]

    def line(cells: list[str]) -> str:
        return "| " + " | ".join(c.ljust(w) if i < left else c.rjust(w)
                                 for i, (c, w) in enumerate(zip(cells, widths))) + " |"

    rule = "| " + " | ".join(":" + "-" * (w - 1) if i < left else "-" * (w - 1) + ":"
                             for i, w in enumerate(widths)) + " |"
    return [line(header), rule, *(line(r) for r in rows)]


def _md(text: str) -> str:
    for char in ("\\", "*", "|", "_"):
        text = text.replace(char, "\\" + char)
    return text


def report_markdown(t2: pd.DataFrame, t3: pd.DataFrame, *,
                    figures: Sequence[str] = ()) -> str:
    """Both tables as a Markdown document, with the paper's values beside the simulated ones.

    Parameters
    ----------
    t2, t3 : pandas.DataFrame
        Tables from :func:`table2` and :func:`table3`.
    figures : sequence of str, optional
        File names of figures to link at the end (relative to the document).

    Returns
    -------
    str
        A title, Table 2 as a pipe table (rows components; per axis simulated mean, SD and
        the paper's value; bold: the predominant component of each axis), Table 3 in the
        paper's layout (one column pair F, p per effect; rows simulated then paper for each
        dependent variable; significant F as ``**5.25**\\*``), its note with the degrees of
        freedom, one line per dependent variable on the significant effects, and the
        figures. Ends with a newline.
    """
    unit = t2.attrs.get("unit", "N")
    lines = ["# Friction study: simulated results beside the published ones", "",
             f"Published values: {_md(PAPER)}.", ""]
    lines += [(f"## Table 2. Mean distance between the HI control force and its components "
               f"({unit})"), ""]
    header = ["Component"]
    for axis in AXES:
        header += [f"{axis.upper()} simulated", f"{axis.upper()} SD", f"{axis.upper()} paper"]
    sim_best, paper_best = _predominant(t2, "simulated"), _predominant(t2, "paper")
    rows = []
    for component in COMPONENTS:
        row = [_COMPONENT_LABELS[component]]
        for axis in AXES:
            mean = _n(float(t2.loc[component, (axis, "simulated")]))
            paper = _n(float(t2.loc[component, (axis, "paper")]))
            row += [f"**{mean}**" if sim_best[axis] == component else mean,
                    _n(float(t2.loc[component, (axis, "sd")])),
                    f"**{paper}**" if paper_best[axis] == component else paper]
        rows.append(row)
    lines += _pipe_table(header, rows) + ["", f"*Note.* {_md(_table2_caption(t2))}", ""]

    alpha = float(t3.attrs.get("alpha", ALPHA))
    lines += ["## Table 3. Repeated-measures ANOVA on Realism and Perceived Load", ""]
    header = ["Dependent variable", "Values"]
    for effect in EFFECTS:
        header += [f"{_label(effect)} F", f"{_label(effect)} p"]
    rows = []
    for dv in t3.index:
        label = _DV_LABELS.get(str(dv), str(dv))
        simulated, paper = [label, "simulated"], [label, "paper"]
        for effect in EFFECTS:
            f, p = float(t3.loc[dv, (effect, "F")]), float(t3.loc[dv, (effect, "p")])
            f_text = format_f(f)
            simulated += [f"**{f_text}**\\*" if p < alpha else f_text, format_p_value(p, alpha)]
            paper_f, paper_p = _paper_text(str(dv), effect, t3)
            marked = float(t3.loc[dv, (effect, "paper_p")]) < alpha
            paper += [f"**{paper_f}**\\*" if marked else paper_f, paper_p]
        rows += [simulated, paper]
    lines += _pipe_table(header, rows, left=2) + ["", f"*Note.* {_md(_table3_note(t3))}", ""]
    lines += [f"- {_md(line)}" for line in _summary_lines(t3)]
    if figures:
        lines += ["", "## Figures", ""]
        lines += [f"![{Path(name).stem}]({name})" for name in figures]
    return "\n".join(lines) + "\n"


def _json_float(value: Any) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def report_dict(t2: pd.DataFrame, t3: pd.DataFrame) -> dict[str, Any]:
    """Both tables as plain, JSON-serialisable data.

    Parameters
    ----------
    t2, t3 : pandas.DataFrame
        Tables from :func:`table2` and :func:`table3`.

    Returns
    -------
    dict
        ``{"source": PAPER, "table2": {"condition", "n_trials", "n_participants", "unit",
        "rows": [{"component", "axis", "simulated", "sd", "n", "paper"}, ...]},
        "table3": {"alpha", "n_subjects", "rows": [{"dv", "effect", "df1", "df2", "F", "p",
        "paper_F", "paper_p", "significant", "paper_significant"}, ...]},
        "significant": {dv: {"simulated": [...], "paper": [...]}}}``; undefined numbers are
        ``None``.
    """
    alpha = float(t3.attrs.get("alpha", ALPHA))
    rows2 = [
        {"component": component, "axis": axis,
         "simulated": _json_float(t2.loc[component, (axis, "simulated")]),
         "sd": _json_float(t2.loc[component, (axis, "sd")]),
         "n": int(t2.loc[component, (axis, "n")]),
         "paper": _json_float(t2.loc[component, (axis, "paper")])}
        for component in COMPONENTS for axis in AXES
    ]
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
        "table2": {"condition": t2.attrs.get("condition"),
                   "n_trials": t2.attrs.get("n_trials"),
                   "n_participants": t2.attrs.get("n_participants"),
                   "unit": t2.attrs.get("unit", "N"), "rows": rows2},
        "table3": {"alpha": alpha, "n_subjects": dict(t3.attrs.get("n_subjects", {})),
                   "rows": rows3},
        "significant": significant_effects(t3),
    }


# --------------------------------------------------------------------------- figures


def _new_figure(width: float, height: float, *, rows: int = 1, cols: int = 1, **kwargs: Any):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width, height), dpi=_DPI, layout="constrained")
    FigureCanvasAgg(figure)
    return figure, figure.subplots(rows, cols, squeeze=False, **kwargs)


def _recording_path(folder: Path, participant: str, session: Any) -> Path:
    """``DIR/sub-01/sub-01_ses-01.mcap``, as :func:`study.session.recording_path` names it."""
    return folder / participant / f"{participant}_ses-{int(session):02d}.mcap"


def _pick_trial(trials: pd.DataFrame, participant: str | None, trial: int | None,
                condition: str) -> pd.Series:
    """The ``trials.csv`` row Fig. 8 draws."""
    for column in ("participant", "session", "trial", "condition"):
        if column not in trials.columns:
            raise DataError(f"trials.csv: no column {column!r}")
    virtual = _virtual(trials)
    ok = virtual["status"].astype(str) == "ok" if "status" in virtual.columns else \
        pd.Series(True, index=virtual.index)
    numbers = pd.to_numeric(virtual["trial"], errors="coerce")
    if trial is not None:
        if participant is None:
            raise DataError("a trial number is per participant: give the participant too")
        rows = virtual[(virtual["participant"].astype(str) == str(participant))
                       & (numbers == int(trial))]
        if rows.empty:
            raise DataError(f"trials.csv: no virtual trial {trial} of participant {participant}")
        return rows.iloc[0]
    rows = virtual[ok & (virtual["condition"].astype(str) == str(condition))]
    if participant is not None:
        rows = rows[rows["participant"].astype(str) == str(participant)]
    if rows.empty:
        who = f" of participant {participant}" if participant is not None else ""
        raise DataError(f"trials.csv: no ok trial of condition {condition!r}{who}")
    first = rows["participant"].iloc[0]
    rows = rows[rows["participant"] == first]
    return rows.loc[pd.to_numeric(rows["trial"], errors="coerce").idxmin()]


def figure8(folder: Path, participant: str | None = None, trial: int | None = None,
            path: Path | None = None, *, condition: str = PAPER_CONDITION) -> Path:
    """Fig. 8: the HI control force and its components over one trial, per axis.

    Parameters
    ----------
    folder : path
        The run folder (``trials.csv`` and the recordings ``sub-XX/sub-XX_ses-YY.mcap``).
    participant : str, optional
        Participant label (``"sub-01"``); by default the first participant of
        ``trials.csv`` with an ``ok`` trial of ``condition``.
    trial : int, optional
        Trial number (the ``trial`` column, per participant); by default the participant's
        first ``ok`` trial of ``condition``. Needs ``participant``.
    path : path, optional
        PNG file to write; ``folder/figure8.png`` by default.
    condition : str, optional
        Condition whose trial is drawn by default, ``"C8"``.

    Returns
    -------
    pathlib.Path
        The PNG written: three panels (X, Y, Z; force in N against trial time in s) with,
        as in the paper, the HI control force (black line), the damping compensation (red
        dotted), the inertia compensation (green dashed) and the force on the virtual object
        (blue dash-dot), from the fields ``force_{hi,damping,inertia,coupling}_{x,y,z}_n`` of
        :data:`STATE_TOPIC`.

    Raises
    ------
    RunFolderError
        If the folder has no ``trials.csv`` or no recording of the trial's session.
    DataError
        If no trial matches, or the recording lacks the topic, a field or the trial's
        samples.
    RecordingError
        If the recording cannot be read.
    """
    from study.recording import read_topics

    folder = Path(folder)
    row = _pick_trial(load_trials(folder), participant, trial, condition)
    who, number = str(row["participant"]), int(row["trial"])
    recording = _recording_path(folder, who, row["session"])
    if not recording.is_file():
        raise RunFolderError(f"{folder}: no recording {recording.relative_to(folder)} of "
                             f"{who}, trial {number}")
    frames = read_topics(recording, topics=[STATE_TOPIC])
    if STATE_TOPIC not in frames:
        raise DataError(f"{recording}: no topic {STATE_TOPIC}")
    samples = frames[STATE_TOPIC]
    fields = ["trial", "t", *(_force_field(part, axis) for part in _FORCES for axis in AXES)]
    missing = [f for f in fields if f not in samples.columns]
    if missing:
        raise DataError(f"{recording}: {STATE_TOPIC} lacks field(s) {', '.join(missing)}")
    samples = samples[samples["trial"] == number]
    if samples.empty:
        raise DataError(f"{recording}: no samples of trial {number} on {STATE_TOPIC}")

    styles = {"total": ("black", "-", "HI control effort"),
              "damping": ("tab:red", ":", "Damping compensation"),
              "inertia": ("tab:green", "--", "Inertia compensation"),
              "object": ("tab:blue", "-.", "Force on the virtual object")}
    figure, axes = _new_figure(6.4, 7.2, rows=3, sharex=True)
    t = samples["t"].to_numpy(dtype=float)
    for ax, axis in zip(axes[:, 0], AXES):
        for part in ("damping", "inertia", "object", "total"):
            color, line, label = styles[part]
            ax.plot(t, samples[_force_field(part, axis)].to_numpy(dtype=float), color=color,
                    linestyle=line, linewidth=1.6 if part == "total" else 1.2, label=label)
        ax.set_ylabel(f"{axis.upper()} (N)")
        ax.grid(color="0.9")
    axes[-1, 0].set_xlabel("time (s)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    figure.legend(handles, labels, loc="outside lower center", ncols=2, fontsize="small",
                  frameon=False)
    figure.suptitle(f"{who}, trial {number} ({row['condition']}): HI control effort and its "
                    "components", fontsize="medium")
    path = folder / "figure8.png" if path is None else Path(path)
    figure.savefig(path, format="png")
    return path


def _cells(trials: pd.DataFrame, dv: str) -> pd.DataFrame:
    """Per participant and cell of the full design, the mean of ``dv`` (ok virtual trials),
    factors categorical with ``off`` before ``on`` (:func:`study.analysis.cell_means`)."""
    cells = cell_means(_virtual(trials), dv, FACTORS, order={f: _LEVEL_ORDER for f in FACTORS})
    for factor in FACTORS:
        cells[factor] = cells[factor].cat.remove_unused_categories()
    return cells


def _test_text(result: AnovaResult, effect: str) -> str:
    found = {_canonical(e.effect): e for e in result.effects}.get(effect)
    if found is None:
        return ""
    p = format_p_value(found.p)
    relation = "" if p.startswith("<") or p == "n/a" else "= "
    return f"F({found.df1}, {found.df2}) = {format_f(found.F)}, p {relation}{p}"


def figure9(trials: pd.DataFrame, results: Sequence[AnovaResult], path: Path) -> Path:
    """Fig. 9: main effect of ``mu1`` on perceived load, ``mu1 x mu2`` interaction on realism.

    Parameters
    ----------
    trials : pandas.DataFrame
        A friction run's ``trials.csv``; ok virtual trials are averaged per participant and
        cell of the full design first, so every cell weighs as in the ANOVA.
    results : sequence of AnovaResult
        The run's analyses (:func:`study.analysis.analyze_run`); their tests are
        quoted in the panel titles beside the paper's.
    path : path
        PNG file to write.

    Returns
    -------
    pathlib.Path
        The PNG written: left, a bar graph of perceived load by ``mu1`` with 95%
        within-subject (Cousineau-Morey) intervals and a line at 4 (the same effort as
        with the real object); right, an interaction plot of realism with ``mu2`` on the
        horizontal axis and one line per level of ``mu1``. Both on the 1-7 scale.

    Raises
    ------
    DataError
        If a column or an analysis is missing, or a participant lacks a cell.
    """
    from study.reports.figures import bar_graph, interaction_plot

    check_friction_trials(trials)
    by_dv = _by_dv(results)
    figure, axes = _new_figure(9.6, 4.0, cols=2)
    left, right = axes[0]
    bar_graph(_cells(trials, "perceived_load"), "perceived_load", "mu1", "participant", ax=left)
    left.axhline(4.0, color="0.4", linestyle="--", linewidth=1.0, zorder=1)
    interaction_plot(_cells(trials, "realism"), "realism", "mu2", "mu1", "participant", ax=right)
    for ax, dv, effect, x in ((left, "perceived_load", "mu1", "mu1"),
                              (right, "realism", "mu1:mu2", "mu2")):
        ax.set_ylim(1.0, 7.0)
        ax.set_ylabel(f"{_DV_LABELS[dv]} (1-7)\nmean ± 95% within-subject CI")
        ax.set_xlabel(f"{_FACTOR_LABELS[x]} compensation")
        paper_f, paper_p = PAPER_TABLE3_TEXT[dv][effect]
        ax.set_title(f"{_DV_LABELS[dv]}: {_label(effect)}\n{_test_text(by_dv[dv], effect)} "
                     f"(paper: F = {paper_f}, p = {paper_p})", fontsize="medium")
    legend = right.get_legend()
    if legend is not None:
        legend.set_title(f"{_FACTOR_LABELS['mu1']} compensation")
    path = Path(path)
    figure.savefig(path, format="png")
    return path


# --------------------------------------------------------------------------- the report


@dataclass(frozen=True, eq=False)
class FrictionReport:
    """The analysis of a friction run and its Tables 2 and 3.

    Attributes
    ----------
    folder : pathlib.Path
        The run folder.
    trials : pandas.DataFrame
        Its ``trials.csv`` (as :func:`study.run_folder.load_trials` reads it).
    results : tuple of AnovaResult
        The protocol's analysis (:func:`study.analysis.analyze_run`).
    table2 : pandas.DataFrame
        :func:`table2` of condition ``C8``.
    table3 : pandas.DataFrame
        :func:`table3` of ``results``.
    files : tuple of pathlib.Path
        The files :func:`write` wrote (none before).
    """

    folder: Path
    trials: pd.DataFrame
    results: tuple[AnovaResult, ...]
    table2: pd.DataFrame
    table3: pd.DataFrame
    files: tuple[Path, ...] = ()

    def render(self) -> RenderableType:
        """Both tables for the terminal (:func:`render_report`)."""
        return render_report(self.table2, self.table3)

    def to_markdown(self, figures: Sequence[str] = ()) -> str:
        """Both tables as Markdown (:func:`report_markdown`)."""
        return report_markdown(self.table2, self.table3, figures=figures)

    def to_dict(self) -> dict[str, Any]:
        """Both tables as JSON-serialisable data (:func:`report_dict`)."""
        return report_dict(self.table2, self.table3)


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
                          table2=table2(trials), table3=table3(results))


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
