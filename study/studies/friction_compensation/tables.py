"""Tables 2 and 3 of the friction study from a run folder's trials and analyses, beside the
published ones (:mod:`~study.studies.friction_compensation.published`): pure DataFrames."""

from __future__ import annotations

import math
from collections.abc import Sequence

import pandas as pd

from study.errors import DataError
from study.run.analysis import analysed_values
from study.stats.anova import AnovaResult
from study.stats.tables import ALPHA
from study.studies.friction_compensation.published import (AXES, COMPONENTS, DVS, EFFECTS,
                                                          FACTORS, PAPER_CONDITION, PAPER_TABLE2,
                                                          PAPER_TABLE3)

__all__ = ["FRICTION_COLUMNS", "TABLE2_WINDOWS", "canonical_effect", "check_friction_trials",
           "has_window", "predominant", "results_by_dv", "significant_effects", "table2",
           "table3", "virtual_trials"]

_TABLE2_STATISTICS = ("simulated", "sd", "n", "paper")
_TABLE3_STATISTICS = ("F", "p", "df1", "df2", "paper_F", "paper_p")

FRICTION_COLUMNS: tuple[str, ...] = (
    "participant", "session", "trial", "condition", "status", *FACTORS, *DVS,
    *(f"dist_{component}_{axis}" for component in COMPONENTS for axis in AXES),
)
"""Columns of ``trials.csv`` the report needs (``kind``, when present, tells the reference
trials with the real object, ``real``, from the trials of the conditions, ``virtual``)."""


TABLE2_WINDOWS: dict[str, tuple[str, str]] = {
    "trial": ("", "movement and hold"),
    "movement": ("_movement", "movement only"),
}
"""Windows of Table 2's distance: name -> (suffix of the ``dist_{component}_{axis}`` columns,
what the window holds). 004 does not say over which part of the trial its distance is averaged;
the report prints both."""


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


def virtual_trials(trials: pd.DataFrame) -> pd.DataFrame:
    """The trials of the conditions: reference trials with the real object left out."""
    if "kind" in trials.columns:
        trials = trials[trials["kind"].astype(str) == "virtual"]
    return trials


# --------------------------------------------------------------------------- Table 2


def table2(trials: pd.DataFrame, condition: str = PAPER_CONDITION,
           window: str = "trial") -> pd.DataFrame:
    """Table 2: mean distance between the HI control force and each component, per axis.

    The averaging: per trial, the mean over the window's controller samples of
    ``|F_HI,i - F_c,i|`` (the run's measures); then the mean and SD of those over the trials.

    Parameters
    ----------
    trials : pandas.DataFrame
        A friction run's ``trials.csv`` (as from :func:`study.run.folder.load_trials`).
        Only trials of ``condition`` of kind ``virtual`` (every row if there is no ``kind``
        column) with status ``ok`` are used.
    condition : str, optional
        Condition label, ``"C8"`` (the paper's condition 8) by default.
    window : {"trial", "movement"}, optional
        :data:`TABLE2_WINDOWS`: the whole trial (movement and hold, columns
        ``dist_{component}_{axis}``) or the movement only (``..._movement``).

    Returns
    -------
    pandas.DataFrame
        Index: :data:`COMPONENTS` (name ``"component"``). Columns: a
        ``(axis, statistic)`` MultiIndex, axes :data:`AXES` and statistics ``simulated``
        (mean over trials of ``dist_{component}_{axis}``, N), ``sd`` (standard deviation over
        trials, ``ddof=1``, N), ``n`` (trials) and ``paper`` (:data:`PAPER_TABLE2`, N).
        ``attrs``: ``condition``, ``n_trials`` and ``n_participants`` (trials and
        participants with at least one value), ``unit`` (``"N"``), ``window`` and
        ``window_text`` (what it holds).

    Raises
    ------
    DataError
        If a column is missing, or no ``ok`` trial of ``condition`` has a distance.
    ValueError
        If ``window`` is not one of :data:`TABLE2_WINDOWS`.
    """
    if window not in TABLE2_WINDOWS:
        raise ValueError(f"window must be one of {', '.join(TABLE2_WINDOWS)}, found {window!r}")
    suffix, window_text = TABLE2_WINDOWS[window]
    check_friction_trials(trials)
    columns = [f"dist_{c}_{a}{suffix}" for c in COMPONENTS for a in AXES]
    missing = [column for column in columns if column not in trials.columns]
    if missing:
        raise DataError(f"trials.csv: no Table 2 distances over the {window_text}: missing "
                        f"column(s) {', '.join(missing)}")
    virtual = virtual_trials(trials)
    rows = virtual[virtual["condition"].astype(str) == str(condition)]
    if rows.empty:
        present = sorted(map(str, pd.unique(virtual["condition"].dropna())))
        raise DataError(f"trials.csv: no trial of condition {condition!r} (conditions: "
                        f"{', '.join(present) or 'none'})")
    values = pd.DataFrame({f"dist_{c}_{a}": analysed_values(rows, f"dist_{c}_{a}{suffix}")
                           for c in COMPONENTS for a in AXES})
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
        window=window,
        window_text=window_text,
    )
    return out


def has_window(trials: pd.DataFrame, window: str) -> bool:
    """Whether a trial table has Table 2's distances over ``window`` (runs recorded before the
    movement-only distances existed have only the whole trial's)."""
    if window not in TABLE2_WINDOWS:
        raise ValueError(f"window must be one of {', '.join(TABLE2_WINDOWS)}, found {window!r}")
    suffix = TABLE2_WINDOWS[window][0]
    return all(f"dist_{c}_{a}{suffix}" in trials.columns for c in COMPONENTS for a in AXES)


def predominant(t2: pd.DataFrame, statistic: str) -> dict[str, str | None]:
    """Per axis, the component with the smallest distance (None if all are NaN)."""
    out: dict[str, str | None] = {}
    for axis in AXES:
        column = t2[(axis, statistic)].astype(float)
        out[axis] = None if column.isna().all() else str(column.idxmin())
    return out


# --------------------------------------------------------------------------- Table 3


def results_by_dv(results: Sequence[AnovaResult]) -> dict[str, AnovaResult]:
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


def canonical_effect(effect: str) -> str:
    """``"mu2:mu1"`` -> ``"mu1:mu2"``: factors in the order of :data:`FACTORS`."""
    names = effect.split(":")
    return ":".join(sorted(names, key=lambda n: FACTORS.index(n) if n in FACTORS else len(FACTORS)))


def table3(results: Sequence[AnovaResult]) -> pd.DataFrame:
    """Table 3: repeated-measures ANOVA on realism and perceived load, beside the paper's.

    Parameters
    ----------
    results : sequence of AnovaResult
        The run's analyses (as from :func:`study.run.analysis.analyze_run`); those of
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
    by_dv = results_by_dv(results)
    columns = pd.MultiIndex.from_product([list(EFFECTS), list(_TABLE3_STATISTICS)],
                                         names=["effect", "statistic"])
    out = pd.DataFrame(index=pd.Index(list(DVS), name="dv"), columns=columns, dtype=float)
    for dv in DVS:
        effects = {canonical_effect(e.effect): e for e in by_dv[dv].effects}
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

