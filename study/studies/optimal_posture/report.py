"""The report of an optimal-posture run: ``zwidth.csv`` and the Z-width figure (003, Fig. 12).

Each trial of the run is one collision at one ``(region, posture, K, B)``; its
``unstable_contact`` and ``marginal_contact`` measures are the verdict of
:func:`study.stability.verdict.collision_verdict`. A stiffness level is unstable when any of its
collisions (any participant, any repetition) is, marginal when none is and any is marginal,
stable otherwise. ``K_max`` of a ``(region, posture, B)`` is the largest level judged stable
below the first unstable one (:func:`~study.stability.verdict.zwidth_limit`, as
:func:`~study.stability.zwidth.simulate_zwidth` reads its grid), NaN when there is none;
``K_marginal`` lists the levels judged marginal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from rich.table import Table

from study.errors import DataError
from study.files import atomic_write
from study.protocol.load import load_spec
from study.reports.canvas import new_figure, save_figure
from study.reports.zwidth_figure import region_zwidth
from study.run.folder import PROTOCOL_FILE, load_trials
from study.stability.verdict import MARGINAL, STABLE, UNSTABLE, zwidth_limit

__all__ = ["PostureReport", "zwidth_rows", "zwidth_csv", "write", "FACTORS"]

FACTORS = ("region", "posture", "K", "B")
"""The factors the report needs, named so in the protocol."""


def zwidth_rows(folder: Path) -> list[dict[str, Any]]:
    """``{region, posture, B, K_max, K_marginal}`` per region, posture and B of a run (N/m,
    N s/m; ``K_marginal`` a list)."""
    spec, _ = load_spec(folder / PROTOCOL_FILE)
    missing = [f for f in FACTORS if f not in spec.factors]
    if missing:
        raise DataError(f"{folder}: the optimal-posture report needs factors "
                        f"{', '.join(FACTORS)}; the protocol lacks {', '.join(missing)}")
    trials = load_trials(folder)
    for column in ("unstable_contact", "marginal_contact"):
        if column not in trials:
            raise DataError(f"{folder}: trials.csv has no {column} column (task sphere_contact)")
    K = sorted(((label, float(v)) for label, v in spec.factors["K"].levels.items()),
               key=lambda kv: kv[1])
    B = {label: float(v) for label, v in spec.factors["B"].levels.items()}
    rows = []
    for region in spec.factors["region"].levels:
        for posture in spec.factors["posture"].levels:
            for b_label, b in sorted(B.items(), key=lambda kv: kv[1]):
                cell = trials[(trials["region"] == region) & (trials["posture"] == posture)
                              & (trials["B"] == b_label)]
                verdicts = []
                for k_label, _ in K:
                    level = cell[cell["K"] == k_label]
                    if level.empty:
                        raise DataError(f"{folder}: no trial of region {region}, posture "
                                        f"{posture}, K {k_label}, B {b_label} (an unfinished "
                                        "run? finish it with --resume)")
                    verdicts.append(
                        UNSTABLE if ((level["unstable_contact"].astype(float) > 0).any()
                                     or (level["status"] != "ok").any())
                        else MARGINAL if (level["marginal_contact"].astype(float) > 0).any()
                        else STABLE)
                stiffness = [k for _, k in K]
                rows.append({"region": region, "posture": posture, "B": b,
                             "K_max": zwidth_limit(stiffness, verdicts),
                             "K_marginal": [k for k, v in zip(stiffness, verdicts)
                                            if v == MARGINAL]})
    return rows


@dataclass(frozen=True, eq=False)
class PostureReport:
    """The report (:class:`~study.reports.contract.Report`)."""

    rows: tuple[dict[str, Any], ...]
    files: tuple[Path, ...] = ()
    results: tuple = ()

    def render(self) -> Table:
        """K_max per B (rows) and region x posture (columns), the marginal levels beside."""
        table = Table(title="Z-width K_max (N/m) per region and posture, device alone "
                            "(003, Fig. 12); in brackets the levels judged marginal")
        table.add_column("B (N s/m)", justify="right")
        cells = sorted({(r["region"], r["posture"]) for r in self.rows})
        for region, posture in cells:
            table.add_column(f"{region}, {posture}", justify="right")
        for b in sorted({r["B"] for r in self.rows}):
            mine = {(r["region"], r["posture"]): r for r in self.rows if r["B"] == b}
            table.add_row(f"{b:g}", *(_cell(mine[c]) for c in cells))
        return table

    def to_dict(self) -> dict[str, Any]:
        """The rows (NaN as None) and the files."""
        return {"zwidth": [{**r, "K_max": None if math.isnan(r["K_max"]) else r["K_max"]}
                           for r in self.rows], "files": [str(f) for f in self.files]}


def _cell(row: dict[str, Any]) -> str:
    text = "none stable" if math.isnan(row["K_max"]) else f"{row['K_max']:g}"
    if row["K_marginal"]:
        text += " (" + ", ".join(f"{k:g}" for k in row["K_marginal"]) + ")"
    return text


def zwidth_csv(rows) -> str:
    """``zwidth.csv`` of rows ``{region, posture, B, K_max, K_marginal, ...}``: ``region,
    posture, B, K_max, K_marginal``, an empty ``K_max`` where no stiffness was stable and the
    marginal stiffnesses separated by spaces."""
    return "region,posture,B,K_max,K_marginal\n" + "".join(
        f"{r['region']},{r['posture']},{r['B']!r},"
        f"{repr(r['K_max']) if math.isfinite(r['K_max']) else ''},"
        f"{' '.join(repr(float(k)) for k in r.get('K_marginal', ()))}\n" for r in rows)


def write(folder: Path) -> PostureReport:
    """Write ``zwidth.csv`` and ``figures/zwidth.png`` into the run folder."""
    folder = Path(folder)
    report = PostureReport(tuple(zwidth_rows(folder)))
    csv = folder / "zwidth.csv"
    atomic_write(csv, zwidth_csv(report.rows))
    figure = folder / "figures" / "zwidth.png"
    figure.parent.mkdir(exist_ok=True)
    _figure(report.rows, figure)
    return replace(report, files=(csv, figure))


def _figure(rows, path: Path) -> None:
    regions = sorted({r["region"] for r in rows})
    figure = new_figure(4.0 * len(regions), 3.6)
    for i, region in enumerate(regions):
        region_zwidth(figure.add_subplot(1, len(regions), i + 1), rows, region)
    save_figure(figure, path, "Z-width", fmt="png", dpi=110)
