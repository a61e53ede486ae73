"""Figures of within-subject studies: main-effect bar graphs and interaction plots.

Error bars are within-subject confidence intervals by the Cousineau-Morey method
(:func:`within_subject_ci`). Between-subject intervals would include the differences
between participants' overall levels, which a repeated-measures design removes from its
tests; these intervals do not, so that they show the precision the ANOVA works with.

Figures are drawn on :class:`matplotlib.figure.Figure` objects with the Agg canvas, never
through :mod:`matplotlib.pyplot`: nothing needs a screen, no global figure state is kept
and the caller's matplotlib backend is left alone.
"""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Hashable, Sequence
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from scipy import stats

from study.errors import DataError, StudyError
from study.protocol.load import load_spec
from study.reports.canvas import new_figure, save_figure
from study.run.analysis import cell_means
from study.run.folder import PROTOCOL_FILE, load_trials
from study.stats.anova import AnovaResult
from study.stats.checks import check_correction
from study.stats.publish import format_f, format_p_value, p_value

__all__ = [
    "FIGURE_FORMATS",
    "bar_graph",
    "figure_name",
    "interaction_plot",
    "plot_run",
    "within_subject_ci",
]

FIGURE_FORMATS: tuple[str, ...] = ("png", "svg", "pdf")
"""File formats :func:`plot_run` writes."""

_FIGSIZE = (4.8, 3.6)
"""Width and height of the figures of :func:`plot_run`, in inches."""

_DPI = 150
"""Resolution of raster figures, in dots per inch."""


_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "<", ">")
_MAX_LISTED = 3


def within_subject_ci(
    data: pd.DataFrame,
    dv: str,
    factors: Sequence[str],
    subject: str,
    *,
    ci: float = 0.95,
) -> pd.DataFrame:
    """Cell means with within-subject confidence intervals (Cousineau-Morey).

    Parameters
    ----------
    data : pandas.DataFrame
        Long format, one row per observation; rows with NaN ``dv`` are ignored.
    dv : str
        Column of the dependent variable (numeric).
    factors : sequence of str
        Within-subject factor columns whose cells are summarised. Levels are taken in
        category order for a categorical column, else in order of first appearance.
    subject : str
        Column identifying the subjects.
    ci : float, optional
        Confidence level in (0, 1), 0.95 by default.

    Returns
    -------
    pandas.DataFrame
        One row per cell (index: the levels, a MultiIndex named after ``factors`` when
        there are several), columns ``mean``, ``half_width``, ``lower``, ``upper`` in units
        of ``dv`` and ``n`` (subjects).

    Raises
    ------
    DataError
        If a column is missing or ``dv`` is not numeric, there are fewer than 2 subjects
        or 2 cells, or a subject has no value in some cell.
    ValueError
        If ``ci`` is not in (0, 1).

    Notes
    -----
    Rows are first averaged per subject and cell, giving ``y[i, j]`` for subject
    ``i = 1..n`` and cell ``j = 1..k`` (cells not in ``factors`` are averaged over, as
    are replicates). Cousineau (2005) removes each subject's overall level::
        w[i, j] = y[i, j] - mean_j' y[i, j'] + mean_i',j' y[i', j']

    and Morey (2008) corrects the variance of the normalised scores, which is biased
    low by the factor ``(k - 1) / k``. The interval of cell ``j`` is::
        mean_i y[i, j]  +/-  t_{(1 + ci) / 2, n - 1} * sd_i(w[i, j]) / sqrt(n) * sqrt(k / (k - 1))

    with ``sd`` the sample standard deviation (``ddof=1``) and ``t`` the Student t
    quantile with ``n - 1`` degrees of freedom.
    """
    _check_ci(ci)
    factors = [str(f) for f in ([factors] if isinstance(factors, str) else factors)]
    if not factors:
        raise DataError("within_subject_ci needs at least one factor")
    missing = [c for c in (dv, subject, *factors) if c not in data.columns]
    if missing:
        raise DataError(
            f"missing column(s) {', '.join(map(repr, missing))}; available columns: "
            f"{', '.join(map(repr, data.columns))}"
        )
    if not pd.api.types.is_numeric_dtype(data[dv]) or pd.api.types.is_complex_dtype(data[dv]):
        raise DataError(f"dependent variable {dv!r} must be numeric, got dtype {data[dv].dtype}")

    levels = [_levels(data[f]) for f in factors]
    frame = pd.DataFrame({c: data[c].astype(object) for c in (subject, *factors)})
    frame[dv] = data[dv].to_numpy(dtype=float, na_value=np.nan)
    frame = frame[frame[dv].notna()]
    subjects = list(pd.unique(data[subject].dropna().astype(object)))
    cells = pd.MultiIndex.from_product(levels, names=factors)
    means = frame.groupby([subject, *factors], sort=False)[dv].mean()
    wide = means.unstack(factors) if len(factors) > 1 else means.unstack(factors[0])
    columns = cells if len(factors) > 1 else cells.get_level_values(0)
    wide = wide.reindex(index=subjects, columns=columns)

    n, k = wide.shape
    if n < 2:
        raise DataError(f"need at least 2 subjects with data in column {dv!r}, got {n}")
    if k < 2:
        raise DataError(
            f"a within-subject interval needs at least 2 cells; {', '.join(factors)} has {k}"
        )
    y = wide.to_numpy(dtype=float)
    incomplete = [str(s) for s, row in zip(subjects, y) if np.isnan(row).any()]
    if incomplete:
        listed = ", ".join(incomplete[:_MAX_LISTED])
        more = len(incomplete) - _MAX_LISTED
        raise DataError(
            f"subject(s) {listed}{f' and {more} more' if more > 0 else ''} lack a value of "
            f"{dv!r} in some cell of {' x '.join(factors)}; every subject needs every cell"
        )

    normalised = y - y.mean(axis=1, keepdims=True) + y.mean()
    sd = normalised.std(axis=0, ddof=1)
    half = stats.t.ppf((1 + ci) / 2, n - 1) * sd / math.sqrt(n) * math.sqrt(k / (k - 1))
    cell_means = y.mean(axis=0)
    return pd.DataFrame(
        {
            "mean": cell_means,
            "half_width": half,
            "lower": cell_means - half,
            "upper": cell_means + half,
            "n": n,
        },
        index=columns,
    )


def bar_graph(
    data: pd.DataFrame,
    dv: str,
    factor: str,
    subject: str,
    *,
    ci: float = 0.95,
    ax: Axes | None = None,
) -> Axes:
    """Bar graph of the mean of each level of a factor, with within-subject CI bars.

    Parameters
    ----------
    data : pandas.DataFrame
        Long format. Rows are averaged per subject and level, so pass one row per subject
        and cell of the full design to weigh every cell equally.
    dv, factor, subject : str
        Columns of the dependent variable, the factor and the subjects.
    ci : float, optional
        Confidence level of the error bars (Cousineau-Morey, see
        :func:`within_subject_ci`), 0.95 by default.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; by default a new figure on the Agg canvas.

    Returns
    -------
    matplotlib.axes.Axes
        One bar per level in level order, labelled with the level; x label ``factor``, y
        label ``dv`` and the interval used.

    Raises
    ------
    DataError, ValueError
        As for :func:`within_subject_ci`.
    """
    summary = within_subject_ci(data, dv, [factor], subject, ci=ci)
    ax = _new_axes() if ax is None else ax
    positions = np.arange(len(summary))
    means = summary["mean"].to_numpy(dtype=float)
    ax.bar(positions, means, width=0.6, color="0.75", edgecolor="black", linewidth=0.8,
           zorder=2)
    ax.errorbar(positions, means, yerr=summary["half_width"].to_numpy(dtype=float),
                fmt="none", ecolor="black", elinewidth=1.0, capsize=4, zorder=3)
    ax.set_xticks(positions, [str(level) for level in summary.index])
    ax.set_xlim(-0.6, len(summary) - 0.4)
    ax.set_xlabel(factor)
    ax.set_ylabel(_y_label(dv, ci))
    ax.grid(axis="y", color="0.9", zorder=0)
    return ax


def interaction_plot(
    data: pd.DataFrame,
    dv: str,
    x: str,
    trace: str,
    subject: str,
    *,
    ci: float = 0.95,
    ax: Axes | None = None,
) -> Axes:
    """Interaction plot: means per level of ``x``, one line per level of ``trace``.

    Parameters
    ----------
    data : pandas.DataFrame
        Long format. Rows are averaged per subject and ``x`` x ``trace`` cell, so pass one
        row per subject and cell of the full design to weigh every cell equally.
    dv, x, trace, subject : str
        Columns of the dependent variable, the factor on the horizontal axis, the factor
        drawn as separate lines and the subjects.
    ci : float, optional
        Confidence level of the error bars, 0.95 by default. The intervals are
        Cousineau-Morey within-subject intervals over the ``x`` x ``trace`` cells (see
        :func:`within_subject_ci`).
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; by default a new figure on the Agg canvas.

    Returns
    -------
    matplotlib.axes.Axes
        Lines with markers and error bars (dodged slightly sideways so that they do not
        overlap), x ticks labelled with the levels of ``x``, a legend titled ``trace``
        with its levels, x label ``x``, y label ``dv`` and the interval used.

    Raises
    ------
    DataError, ValueError
        As for :func:`within_subject_ci`; DataError also if ``x`` and ``trace`` are the
        same column.
    """
    if x == trace:
        raise DataError(f"x and trace are both {x!r}; an interaction needs two factors")
    summary = within_subject_ci(data, dv, [x, trace], subject, ci=ci)
    x_levels = list(dict.fromkeys(summary.index.get_level_values(0)))
    trace_levels = list(dict.fromkeys(summary.index.get_level_values(1)))
    ax = _new_axes() if ax is None else ax
    positions = np.arange(len(x_levels))
    spread = 0.08 * (len(trace_levels) - 1)
    offsets = np.linspace(-spread, spread, len(trace_levels)) if len(trace_levels) > 1 else [0.0]
    for index, (level, offset) in enumerate(zip(trace_levels, offsets)):
        rows = summary.xs(level, level=trace).reindex(x_levels)
        ax.errorbar(positions + offset, rows["mean"].to_numpy(dtype=float),
                    yerr=rows["half_width"].to_numpy(dtype=float),
                    marker=_MARKERS[index % len(_MARKERS)], markersize=5, linewidth=1.5,
                    capsize=3, label=str(level), zorder=3)
    ax.set_xticks(positions, [str(level) for level in x_levels])
    ax.set_xlim(-0.5, len(x_levels) - 0.5)
    ax.set_xlabel(x)
    ax.set_ylabel(_y_label(dv, ci))
    ax.legend(title=trace, fontsize="small", title_fontsize="small", frameon=False)
    ax.grid(axis="y", color="0.9", zorder=0)
    return ax


def figure_name(dv: str, factors: Sequence[str]) -> str:
    """File name stem of a figure of :func:`plot_run`.

    Parameters
    ----------
    dv : str
        Dependent variable.
    factors : sequence of str
        One factor (main-effect bar graph) or two (interaction plot, ``x`` first).

    Returns
    -------
    str
        ``"{dv}_{factor}"`` or ``"{dv}_{a}_x_{b}"``, with every character other than
        letters, digits, ``.``, ``-`` and ``_`` replaced by ``_``.
    """
    return "_x_".join([f"{_safe(dv)}_{_safe(factors[0])}", *(_safe(f) for f in factors[1:])])


def plot_run(
    folder: Path,
    results: Sequence[AnovaResult],
    out_dir: Path,
    formats: Sequence[str] = ("png",),
    *,
    ci: float = 0.95,
    correction: str = "none",
) -> list[Path]:
    """Draw the figures of a run's analysis: main effects and two-way interactions.

    Parameters
    ----------
    folder : path
        Run folder; its ``trials.csv`` is read with
        :func:`study.run.folder.load_trials`.
    results : sequence of AnovaResult
        The analyses of the run (as from :func:`study.run.analysis.analyze_run`); each
        gives the dependent variable, factors, subject column and level order to draw.
    out_dir : path
        Output folder, created if missing; existing figures are overwritten.
    formats : sequence of str, optional
        File formats among :data:`FIGURE_FORMATS`, ``("png",)`` by default.
    ci : float, optional
        Confidence level of the within-subject error bars, 0.95 by default.
    correction : {"none", "gg", "hf"}, optional
        Which p-value the titles quote (see :func:`study.stats.publish.p_value`).

    Returns
    -------
    list of pathlib.Path
        For each result in order: a bar graph per factor (``{dv}_{factor}.{fmt}``, factors
        in the order of ``within``), then an interaction plot per pair of factors
        (``{dv}_{a}_x_{b}.{fmt}``, pairs in :func:`itertools.combinations` order, ``a`` on
        the horizontal axis); each figure in the order of ``formats``. See
        :func:`figure_name`.

    Raises
    ------
    ValueError
        If a format is not supported, or ``ci`` or ``correction`` is invalid.
    RunFolderError
        If the folder has no ``trials.csv``.
    DataError
        If ``trials.csv`` lacks a column of an analysis, or a subject lacks a cell.

    Notes
    -----
    Levels are drawn in the order the run's ``protocol.yaml`` lists them (else in the
    order of ``result.levels``). The data are those the analysis of
    :func:`~study.run.analysis.analyze_run` sees: trials whose ``status`` is not
    ``ok`` are left out, and the observations are averaged per subject and cell of the
    full design before the figures average over the other factors, so every cell weighs
    the same as in the ANOVA. Titles give the dependent
    variable, the effect and its test, e.g. ``F(1, 11) = 5.25, p = 0.048``.
    """
    formats = [str(fmt).lower() for fmt in ([formats] if isinstance(formats, str) else formats)]
    unknown = [fmt for fmt in formats if fmt not in FIGURE_FORMATS]
    if unknown or not formats:
        raise ValueError(
            f"formats must be among {', '.join(FIGURE_FORMATS)}, got {', '.join(formats) or 'none'}"
        )
    _check_ci(ci)
    correction = check_correction(correction)
    results = list(results)
    out_dir = Path(out_dir)
    if not results:
        return []
    trials = load_trials(Path(folder))
    order = _protocol_levels(Path(folder))
    out_dir.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    with matplotlib.rc_context({"svg.hashsalt": "study"}):
        for result in results:
            cells = _cell_means(trials, result, order)
            effects = {e.effect: e for e in result.effects}
            for factor in result.within:
                ax = bar_graph(cells, result.dv, factor, result.subject, ci=ci, ax=_new_axes())
                ax.set_title(_title(result, [factor], effects.get(factor), correction),
                             fontsize="medium")
                paths += _save(ax.figure, out_dir / figure_name(result.dv, [factor]), formats)
            for a, b in itertools.combinations(result.within, 2):
                ax = interaction_plot(cells, result.dv, a, b, result.subject, ci=ci,
                                      ax=_new_axes())
                ax.set_title(_title(result, [a, b], effects.get(f"{a}:{b}"), correction),
                             fontsize="medium")
                paths += _save(ax.figure, out_dir / figure_name(result.dv, [a, b]), formats)
    return paths


# --------------------------------------------------------------------------- helpers


def _check_ci(ci: float) -> None:
    if not (isinstance(ci, (int, float)) and 0 < ci < 1):
        raise ValueError(f"ci must be a confidence level in (0, 1), got {ci!r}")


def _levels(column: pd.Series) -> list[Hashable]:
    """Levels of a factor: category order if categorical, else order of first appearance."""
    present = column.dropna()
    if isinstance(column.dtype, pd.CategoricalDtype):
        seen = set(present.astype(object))
        return [level for level in column.cat.categories if level in seen]
    return list(pd.unique(present.astype(object)))


def _new_axes() -> Axes:
    return new_figure(*_FIGSIZE, dpi=_DPI).add_subplot()


def _y_label(dv: str, ci: float) -> str:
    return f"{dv}\n(mean ± {ci * 100:g}% within-subject CI)"


def _safe(name: Any) -> str:
    return re.sub(r"[^A-Za-z0-9._-]", "_", str(name)) or "_"


def _protocol_levels(folder: Path) -> dict[str, list[str]]:
    """Level labels of each factor in the order the run's protocol lists them.

    Empty when the folder has no readable ``protocol.yaml``: the figures then keep the
    level order of the results.
    """

    path = folder / PROTOCOL_FILE
    if not path.is_file():
        return {}
    try:
        spec, _ = load_spec(path)
    except (StudyError, OSError):
        return {}
    return {name: [str(label) for label in factor.levels] for name, factor in spec.factors.items()}


def _cell_means(
    trials: pd.DataFrame, result: AnovaResult, order: dict[str, list[str]]
) -> pd.DataFrame:
    """Per subject and cell means of ``result.dv`` (:func:`study.run.analysis.cell_means`),
    levels ordered as in ``order`` (the protocol), then as in ``result.levels``, then by first
    appearance in ``trials``."""
    columns = [result.subject, *result.within, result.dv]
    missing = [c for c in columns if c not in trials.columns]
    if missing:
        raise DataError(f"trials.csv: {result.dv}: no column(s) {', '.join(map(repr, missing))}")
    levels = {f: [*order.get(f, ()), *map(str, result.levels.get(f, ()))] for f in result.within}
    return cell_means(trials, result.dv, result.within, subject=result.subject, order=levels)


def _title(result: AnovaResult, factors: list[str], effect: Any, correction: str) -> str:
    heading = f"{result.dv}: {' × '.join(factors)}"
    if effect is None:
        return heading
    p = p_value(result, effect, correction)
    p_text = format_p_value(p)
    p_name = "p" if correction == "none" or effect.df1 == 1 else f"p_{correction.upper()}"
    relation = "" if p_text.startswith("<") or p_text == "n/a" else "= "
    test = f"F({effect.df1}, {effect.df2}) = {format_f(effect.F)}, {p_name} {relation}{p_text}"
    return f"{heading}\n{test}"


def _save(figure: Figure, stem: Path, formats: Sequence[str]) -> list[Path]:
    """Save a figure once per format, without time stamps so reruns give the same files."""
    return [save_figure(figure, stem.with_name(f"{stem.name}.{fmt}"), stem.name, fmt=fmt)
            for fmt in formats]
