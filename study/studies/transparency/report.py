"""The report of a transparency run: the bandwidth per condition beside 001's 7 -> 35 Hz
(``bandwidth.csv``) and the Bode figure as 001's Fig. 7 (``figures/transparency.png``).

Each trial of the run is one chirp (task ``transparency_chirp``). Per condition the report gives
the mean and SD over participants of two bandwidths:
- *closed loop*: ``G_T = F_M / F_D`` as the trial ran, with the condition's controller acting
  (the ``bandwidth_hz`` measure);
- *001's offline evaluation*: ``(F_M + f_P_hat) / F_D`` of the same recording, the manipulator
  force estimated by batch least squares and added back to the measured force, as 001 evaluated
  its method in software on recorded data (``offline_bandwidth_hz``,
  :mod:`study.control.offline_cancellation`). This is the number 001's 35 Hz is comparable with.

The extension factor divides a condition's bandwidth by the reference condition's closed-loop
bandwidth, the reference being the first level of the protocol's first factor (``none`` in
``protocols/transparency.yaml``). 001's values stand beside the levels named ``none`` (7 Hz)
and ``adaptive`` (35 Hz); 001's own evaluation is the reference condition's offline number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from rich.table import Table

from study.control.offline_cancellation import offline_cancellation
from study.errors import DataError
from study.files import atomic_write
from study.protocol.load import load_spec
from study.reports.transparency_figure import bode_figure
from study.run.folder import PROTOCOL_FILE, load_trials
from study.run.recorded import RecordedTrial, condition_means, recorded_transparency
from study.stability.transparency import PUBLISHED_BANDWIDTH_HZ, estimate_transparency
from study.studies.transparency.recordings import chirp_samples, reference_condition

__all__ = ["TransparencyReport", "bandwidth_rows", "write"]

_COLUMNS = ("condition", "n", "bandwidth_hz", "bandwidth_sd_hz", "extension",
            "offline_bandwidth_hz", "offline_bandwidth_sd_hz", "offline_extension",
            "published_bandwidth_hz", "gain_db_at_10hz", "gain_db_at_30hz",
            "estimate_run_error")


def _mean_sd(values) -> tuple[float, float]:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return math.nan, math.nan
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else math.nan


def bandwidth_rows(folder: Path) -> tuple[list[dict[str, Any]], str]:
    """One row per condition (:data:`_COLUMNS`), and the reference condition's name."""
    spec, _ = load_spec(folder / PROTOCOL_FILE)
    trials = load_trials(folder)
    if "bandwidth_hz" not in trials:
        raise DataError(f"{folder}: trials.csv has no bandwidth_hz column (task "
                        "transparency_chirp)")
    conditions = list(dict.fromkeys(trials["condition"]))
    reference = reference_condition(spec, trials)
    rows = []
    ref_bw, _ = _mean_sd(trials.loc[trials["condition"] == reference, "bandwidth_hz"])
    for condition in sorted(conditions, key=lambda c: (c != reference, conditions.index(c))):
        cell = trials[(trials["condition"] == condition) & (trials["status"] == "ok")]
        bw, bw_sd = _mean_sd(cell["bandwidth_hz"])
        off, off_sd = _mean_sd(cell["offline_bandwidth_hz"])
        labels = {str(cell[f].iloc[0]) for f in spec.factors if f in cell and len(cell)}
        published = next((PUBLISHED_BANDWIDTH_HZ[k] for k in PUBLISHED_BANDWIDTH_HZ
                          if k in labels or k == condition), math.nan)
        rows.append({"condition": condition, "n": int(len(cell)), "bandwidth_hz": bw,
                     "bandwidth_sd_hz": bw_sd, "extension": bw / ref_bw,
                     "offline_bandwidth_hz": off, "offline_bandwidth_sd_hz": off_sd,
                     "offline_extension": off / ref_bw, "published_bandwidth_hz": published,
                     "gain_db_at_10hz": _mean_sd(cell["gain_db_at_10hz"])[0],
                     "gain_db_at_30hz": _mean_sd(cell["gain_db_at_30hz"])[0],
                     "estimate_run_error": _mean_sd(cell["estimate_run_error"])[0]})
    return rows, reference


def _fmt(value: float, digits: str = ".1f") -> str:
    return "-" if not math.isfinite(value) else format(value, digits)


@dataclass(frozen=True, eq=False)
class TransparencyReport:
    """The report (:class:`~study.reports.contract.Report`)."""

    rows: tuple[dict[str, Any], ...]
    reference: str
    files: tuple[Path, ...] = ()
    results: tuple = ()

    def render(self) -> Table:
        """Bandwidth per condition, closed loop and by 001's offline evaluation (the gains and
        the estimate's error are in ``bandwidth.csv`` and ``--json``)."""
        table = Table(title=f"Transparency bandwidth (Hz, mean +- SD over participants; x: over "
                            f"{self.reference}'s closed loop; 001, Fig. 7)")
        for col in ("condition", "n", "closed loop", "x", "001 offline", "x", "001"):
            table.add_column(col, justify="left" if col == "condition" else "right",
                             overflow="fold")
        for r in self.rows:
            table.add_row(r["condition"], str(r["n"]),
                          f"{_fmt(r['bandwidth_hz'])} +- {_fmt(r['bandwidth_sd_hz'])}",
                          _fmt(r["extension"], ".2f"),
                          f"{_fmt(r['offline_bandwidth_hz'])} +- "
                          f"{_fmt(r['offline_bandwidth_sd_hz'])}",
                          _fmt(r["offline_extension"], ".2f"),
                          _fmt(r["published_bandwidth_hz"], "g"))
        return table

    def to_dict(self) -> dict[str, Any]:
        """The rows (NaN as None), the reference and the files."""
        return {"reference": self.reference,
                "bandwidth": [{k: (None if isinstance(v, float) and math.isnan(v) else v)
                               for k, v in r.items()} for r in self.rows],
                "files": [str(f) for f in self.files]}


def _csv(rows) -> str:
    def cell(v) -> str:
        if isinstance(v, float):
            return repr(v) if math.isfinite(v) else ""
        return str(v)

    return ",".join(_COLUMNS) + "\n" + "".join(
        ",".join(cell(r[c]) for c in _COLUMNS) + "\n" for r in rows)


def write(folder: Path) -> TransparencyReport:
    """Write ``bandwidth.csv`` and ``figures/transparency.png`` into the run folder."""
    folder = Path(folder)
    rows, reference = bandwidth_rows(folder)
    report = TransparencyReport(tuple(rows), reference)
    csv = folder / "bandwidth.csv"
    atomic_write(csv, _csv(rows))
    figure = folder / "figures" / "transparency.png"
    figure.parent.mkdir(exist_ok=True)
    _figure(folder, reference, figure)
    return replace(report, files=(csv, figure))


def _figure(folder: Path, reference: str, path: Path) -> None:
    """Each condition's mean ``G_T`` from the recordings, and 001's offline evaluation of the
    reference condition's recordings."""

    trials = recorded_transparency(folder)
    curves = condition_means(trials)
    offline = _offline_curves(folder, [t for t in trials if t.condition == reference])
    if offline:
        curves.update(condition_means(offline))
    bode_figure(curves, path)


def _offline_curves(folder: Path, trials) -> list:
    """001's offline compensated ``G_T`` of each of ``trials`` (recomputed from the recording
    with the trial's device and chirp direction)."""
    out = []
    for t, samples, params, device in chirp_samples(folder, trials):
        result = offline_cancellation(samples, t.rate_hz, device, params.task.unit_direction,
                                      filter_hz=params.task.offline_filter_hz)
        estimate = estimate_transparency(samples["desired_force_n"], result.compensated_force,
                                         round(t.rate_hz, 6), band_hz=t.estimate.band_hz,
                                         resolution_hz=params.task.resolution_hz)
        out.append(RecordedTrial(t.recording, t.participant, t.trial,
                                 f"{t.condition}, 001 offline", t.rate_hz, estimate))
    return out
