"""The analysis a protocol asks for, run on a run folder's ``trials.csv``."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from study.errors import DataError, RunFolderError
from study.protocol.load import load_spec
from study.run_folder import PROTOCOL_FILE, TRIALS_FILE, load_trials
from study.stats.anova import AnovaResult, rm_anova
from study.stats.posthoc import PosthocResult, pairwise

__all__ = ["analyze_run", "posthoc_run", "analysed_values", "cell_means"]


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


def _analysis(folder: Path):
    protocol_file = folder / PROTOCOL_FILE
    if not protocol_file.is_file():
        raise RunFolderError(f"{folder}: no protocol.yaml (is it a run folder?)")
    spec, _ = load_spec(protocol_file)
    if spec.analysis is None:
        raise RunFolderError(f"{protocol_file}: the protocol has no analysis section")
    trials = load_trials(folder)
    for factor in spec.analysis.within:
        trials[factor] = trials[factor].astype(str)
    return spec.analysis, trials


def _dv_table(folder: Path, trials: pd.DataFrame, dv: str, within: list[str]) -> pd.DataFrame:
    if dv not in trials.columns:
        raise DataError(f"{folder / TRIALS_FILE}: no column {dv!r}")
    data = trials[["participant", *within]].copy()
    data[dv] = analysed_values(trials, dv)
    return data


def analyze_run(folder: Path, *, drop_incomplete: bool = False) -> list[AnovaResult]:
    """Repeated-measures ANOVA of every dependent variable of the protocol's ``analysis``.

    Only trials with status ``ok`` enter the analysis (:func:`analysed_values`).

    Parameters
    ----------
    folder : pathlib.Path
        The run folder.
    drop_incomplete : bool
        Leave out participants who lack a cell (the result's ``warnings`` name them) instead
        of failing.

    Raises
    ------
    RunFolderError
        If the folder lacks ``protocol.yaml`` or ``trials.csv``, or the protocol has no
        ``analysis`` section.
    DataError
        If a participant lacks a cell (incomplete run, or every trial of a cell unstable).
    """
    folder = Path(folder)
    analysis, trials = _analysis(folder)
    results = []
    for dv in analysis.dvs:
        data = _dv_table(folder, trials, dv, analysis.within)
        try:
            results.append(rm_anova(data, dv=dv, within=analysis.within, subject="participant",
                                    aggregate=analysis.aggregate, drop_incomplete=drop_incomplete))
        except DataError as exc:
            raise DataError(f"{folder / TRIALS_FILE}: {dv}: {exc}") from None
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
    analysis, trials = _analysis(folder)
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
