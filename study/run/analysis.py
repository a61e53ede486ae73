"""The analysis a protocol asks for, run on a run folder's ``trials.csv``."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from study.errors import DataError, RunFolderError
from study.protocol.load import load_spec
from study.run.folder import MANIFEST_FILE, PROTOCOL_FILE, TRIALS_FILE, load_trials
from study.stats.anova import AnovaResult
from study.stats.anova_frame import rm_anova
from study.stats.posthoc import PosthocResult, pairwise

__all__ = ["analyze_run", "posthoc_run", "analysed_values", "cell_means", "check_trials",
           "unfinished"]


def analysed_values(trials: pd.DataFrame, dv: str) -> pd.Series:
    """A dependent variable as the analysis sees it: numeric, NaN for trials not ``ok``.

    A diverged trial has no ratings and its measures describe the divergence, not the
    condition, so it never enters an analysis or a figure.
    """
    values = pd.to_numeric(trials[dv], errors="coerce")
    if "status" in trials.columns:
        values = values.where(trials["status"] == "ok")
    return values


def cell_means(trials: pd.DataFrame, dv: str, within: Sequence[str], *,
               subject: str = "participant",
               order: Mapping[str, Sequence[str]] | None = None) -> pd.DataFrame:
    """Per subject and cell, the mean of ``dv`` over the trials the analysis sees
    (:func:`analysed_values`): one row per subject and cell that has any.

    Parameters
    ----------
    trials : pandas.DataFrame
        Trials with columns ``subject``, ``within`` and ``dv``.
    dv : str
        The dependent variable.
    within : sequence of str
        The factors of the cells.
    subject : str
        The subject column.
    order : mapping of str to sequence of str, optional
        Level order per factor (the protocol's); levels it does not list follow in order of
        first appearance.

    Returns
    -------
    pandas.DataFrame
        Columns ``subject``, ``within`` (categorical, in level order) and ``dv``.
    """
    order = order or {}
    values = analysed_values(trials, dv)
    frame = pd.DataFrame({subject: trials[subject].astype(str)})
    for factor in within:
        column = trials[factor].astype(str)
        known = [*map(str, order.get(factor, ())), *pd.unique(column)]
        frame[factor] = pd.Categorical(column, categories=list(dict.fromkeys(known)))
    frame[dv] = values.to_numpy(dtype=float, na_value=np.nan)
    frame = frame[frame[dv].notna()]
    means = frame.groupby([subject, *within], observed=True, sort=False)[dv]
    cells = means.mean().reset_index()
    for factor in within:
        cells[factor] = pd.Categorical(cells[factor], categories=frame[factor].cat.categories)
    return cells


def _analysis(folder: Path, allow_incomplete: bool = False):
    protocol_file = folder / PROTOCOL_FILE
    if not protocol_file.is_file():
        raise RunFolderError(f"{folder}: no protocol.yaml (is it a run folder?)")
    spec, _ = load_spec(protocol_file)
    if spec.analysis is None:
        raise RunFolderError(f"{protocol_file}: the protocol has no analysis section")
    every = load_trials(folder, kinds=None)
    check_trials(folder, spec, every)
    incomplete = unfinished(folder, len(every))
    if incomplete and not allow_incomplete:
        raise DataError(f"{folder}: {incomplete}; finish it with study run --resume, or analyse "
                        "what there is with --allow-incomplete")
    trials = load_trials(folder)
    for factor in spec.analysis.within:
        trials[factor] = trials[factor].astype(str)
    return spec.analysis, trials, incomplete


def unfinished(folder: Path, rows: int) -> str | None:
    """Why the run in ``folder`` is not finished (its manifest's status and trial count), or
    None when it is or when there is no manifest (a table not written by ``study run``)."""
    try:
        manifest = json.loads((Path(folder) / MANIFEST_FILE).read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as exc:
        raise RunFolderError(f"{folder}: {MANIFEST_FILE} cannot be read ({exc})") from None
    planned = manifest.get("trials_planned")
    status = manifest.get("status")
    if status == "complete" and rows == planned:
        return None
    return f"an unfinished run ({rows} of {planned} planned trials, status {status!r})"


def check_trials(folder: Path, spec: Any, trials: pd.DataFrame) -> None:
    """Refuse a ``trials.csv`` the analysis cannot trust, naming the line and column: a last
    line cut short, a trial that has two rows, a cell of a question or measure that is not a
    number, a rating off its question's scale.

    Raises
    ------
    DataError
        On the first kind of problem found (every offending line of it listed, up to five).
    """
    path = Path(folder) / TRIALS_FILE
    text = path.read_text(encoding="utf-8", errors="replace")
    if text and not text.endswith("\n"):
        raise DataError(f"{path}:{text.count(chr(10)) + 1}: the last line is cut short (a run "
                        "killed while writing it: study run --resume repairs it)")
    key = [c for c in ("participant", "session", "trial") if c in trials.columns]
    repeated = trials[trials.duplicated(key, keep=False)] if key else trials.iloc[:0]
    if len(repeated):
        lines = ", ".join(str(i + 2) for i in repeated.index[:5])
        raise DataError(f"{path}: lines {lines}: the same trial ({', '.join(key)}) has more than "
                        "one row")
    raw = pd.read_csv(path, dtype=str, keep_default_na=False)
    questions = dict(spec.trial.questions)
    for dv in spec.analysis.dvs if spec.analysis is not None else ():
        if dv not in raw.columns:
            continue
        cells = raw[dv].str.strip()
        values = pd.to_numeric(cells.where(cells != ""), errors="coerce")
        bad = cells[(cells != "") & values.isna()]
        if len(bad):
            where = ", ".join(f"line {i + 2} {cell!r}" for i, cell in bad.head(5).items())
            raise DataError(f"{path}: column {dv}: not a number: {where}")
        if dv in questions:
            lo, hi = questions[dv].scale
            off = values[values.notna() & ((values < lo) | (values > hi) | (values % 1 != 0))]
            if len(off):
                where = ", ".join(f"line {i + 2} ({v:g})" for i, v in off.head(5).items())
                raise DataError(f"{path}: column {dv}: off the question's scale {lo}-{hi}: "
                                f"{where}")


def _dv_table(folder: Path, trials: pd.DataFrame, dv: str, within: list[str]) -> pd.DataFrame:
    if dv not in trials.columns:
        raise DataError(f"{folder / TRIALS_FILE}: no column {dv!r}")
    data = trials[["participant", *within]].copy()
    data[dv] = analysed_values(trials, dv)
    return data


def analyze_run(folder: Path, *, drop_incomplete: bool = False,
                allow_incomplete: bool = False) -> list[AnovaResult]:
    """Repeated-measures ANOVA of every dependent variable of the protocol's ``analysis``.

    Only trials with status ``ok`` enter the analysis (:func:`analysed_values`).

    Parameters
    ----------
    folder : pathlib.Path
        The run folder.
    drop_incomplete : bool
        Leave out participants who lack a cell (the result's ``warnings`` name them) instead
        of failing.
    allow_incomplete : bool
        Analyse an unfinished run (its manifest not ``complete``, or fewer rows than planned);
        each result's ``warnings`` then says so.

    Raises
    ------
    RunFolderError
        If the folder lacks ``protocol.yaml`` or ``trials.csv``, or the protocol has no
        ``analysis`` section.
    DataError
        If ``trials.csv`` cannot be trusted (:func:`check_trials`), the run is unfinished and
        ``allow_incomplete`` is false, or a participant lacks a cell.
    """
    folder = Path(folder)
    analysis, trials, incomplete = _analysis(folder, allow_incomplete)
    results = []
    for dv in analysis.dvs:
        data = _dv_table(folder, trials, dv, analysis.within)
        try:
            result = rm_anova(data, dv=dv, within=analysis.within, subject="participant",
                              aggregate=analysis.aggregate, drop_incomplete=drop_incomplete)
        except DataError as exc:
            raise DataError(f"{folder / TRIALS_FILE}: {dv}: {exc}") from None
        if incomplete:
            result = dataclasses.replace(result, warnings=(*result.warnings,
                                                           f"analysed {incomplete}"))
        results.append(result)
    return results


def posthoc_run(folder: Path, results: list[AnovaResult], *, alpha: float = 0.05,
                adjust: str = "holm") -> list[PosthocResult]:
    """Follow-up tests of the significant effects of a run's analysis.

    A significant main effect gets the pairwise comparisons of its levels (if it has more
    than two); a significant two-way interaction gets the simple effects of its first factor
    at each level of the second. Effects of three or more factors are not followed up here.
    p of effects with more than one numerator df is the Greenhouse-Geisser corrected one.
    """
    folder = Path(folder)
    analysis, trials, _ = _analysis(folder, allow_incomplete=True)
    out = []
    for result in results:
        data = _dv_table(folder, trials, result.dv, analysis.within)
        data = data[data["participant"].isin(set(map(str, _subjects(result, data))))]
        for effect in result.effects:
            p = effect.p if effect.df1 == 1 else getattr(effect, "p_gg", effect.p)
            names = effect.effect.split(":")
            if not p < alpha or len(names) > 2:
                continue
            if len(names) == 1 and len(result.levels[names[0]]) < 3:
                continue
            out.append(pairwise(data, result.dv, analysis.within, "participant", names[0],
                                by=names[1] if len(names) == 2 else None, adjust=adjust,
                                aggregate=analysis.aggregate))
    return out


def _subjects(result: AnovaResult, data: pd.DataFrame) -> list:
    dropped = set(getattr(result, "dropped", ()))
    return [s for s in data["participant"].unique() if s not in dropped]
