"""Figs. 8 and 9 of the friction study from a run folder: the HI control force and its
components over one trial, and the effects of ``mu1`` and ``mu1 x mu2`` on the ratings."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from study.errors import DataError, RunFolderError
from study.reports.canvas import new_figure, save_figure
from study.run.analysis import cell_means
from study.run.folder import load_trials, session_recording
from study.stats.anova import AnovaResult
from study.stats.publish import format_f, format_p_value
from study.studies.friction_compensation.published import (AXES, COMPONENTS, DV_LABELS, FACTORS,
                                                          FACTOR_LABELS, LEVEL_ORDER,
                                                          PAPER_CONDITION, PAPER_TABLE3_TEXT,
                                                          effect_label)
from study.studies.friction_compensation.tables import (canonical_effect, check_friction_trials,
                                                       results_by_dv, virtual_trials)
from study.tasks.pick_and_place import TASK as PICK_AND_PLACE

__all__ = ["STATE_TOPIC", "figure8", "figure9"]

STATE_TOPIC = PICK_AND_PLACE.state_topic
"""Recording topic with the per-sample force components of the HI (N) read by
:func:`figure8`."""

_FORCES = ("total", *COMPONENTS)
_FIELD_PART = {"total": "hi", "damping": "damping", "inertia": "inertia", "object": "coupling"}
"""Recorded field of each force of Fig. 8: ``force_{part}_{axis}_n`` on :data:`STATE_TOPIC`
(F_HI is ``force_hi``; the force on the virtual object is the coupling force)."""


def _force_field(part: str, axis: str) -> str:
    return f"force_{_FIELD_PART[part]}_{axis}_n"


_DPI = 150




def _pick_trial(trials: pd.DataFrame, participant: str | None, trial: int | None,
                condition: str) -> pd.Series:
    """The ``trials.csv`` row Fig. 8 draws."""
    for column in ("participant", "session", "trial", "condition"):
        if column not in trials.columns:
            raise DataError(f"trials.csv: no column {column!r}")
    virtual = virtual_trials(trials)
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
    recording = session_recording(folder, who, row["session"])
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
    figure, axes = new_figure(6.4, 7.2, dpi=_DPI, rows=3, sharex=True)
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
    return save_figure(figure, path, path.stem, fmt="png")


def _cells(trials: pd.DataFrame, dv: str) -> pd.DataFrame:
    """Per participant and cell of the full design, the mean of ``dv`` (ok virtual trials),
    factors categorical with ``off`` before ``on`` (:func:`study.run.analysis.cell_means`)."""
    cells = cell_means(virtual_trials(trials), dv, FACTORS, order={f: LEVEL_ORDER for f in FACTORS})
    for factor in FACTORS:
        cells[factor] = cells[factor].cat.remove_unused_categories()
    return cells


def _test_text(result: AnovaResult, effect: str) -> str:
    found = {canonical_effect(e.effect): e for e in result.effects}.get(effect)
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
        The run's analyses (:func:`study.run.analysis.analyze_run`); their tests are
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
    by_dv = results_by_dv(results)
    figure, axes = new_figure(9.6, 4.0, dpi=_DPI, rows=1, cols=2)
    left, right = axes[0]
    bar_graph(_cells(trials, "perceived_load"), "perceived_load", "mu1", "participant", ax=left)
    left.axhline(4.0, color="0.4", linestyle="--", linewidth=1.0, zorder=1)
    interaction_plot(_cells(trials, "realism"), "realism", "mu2", "mu1", "participant", ax=right)
    for ax, dv, effect, x in ((left, "perceived_load", "mu1", "mu1"),
                              (right, "realism", "mu1:mu2", "mu2")):
        ax.set_ylim(1.0, 7.0)
        ax.set_ylabel(f"{DV_LABELS[dv]} (1-7)\nmean ± 95% within-subject CI")
        ax.set_xlabel(f"{FACTOR_LABELS[x]} compensation")
        paper_f, paper_p = PAPER_TABLE3_TEXT[dv][effect]
        ax.set_title(f"{DV_LABELS[dv]}: {effect_label(effect)}\n{_test_text(by_dv[dv], effect)} "
                     f"(paper: F = {paper_f}, p = {paper_p})", fontsize="medium")
    legend = right.get_legend()
    if legend is not None:
        legend.set_title(f"{FACTOR_LABELS['mu1']} compensation")
    path = Path(path)
    return save_figure(figure, path, path.stem, fmt="png")

