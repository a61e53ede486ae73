"""The stability lab's figures: the Z-width (as Fig. 12 of ``003_477622b73940a82c.txt``), the
posture map, and 002's switched environments (as its Figs. 4 and 5)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from study.reports.canvas import new_figure, save_figure

__all__ = ["zwidth_figure", "posture_figure", "switching_figure", "region_zwidth"]


def zwidth_figure(result, path: str | Path) -> Path:
    """Write the Z-width of a :class:`~study.stability.zwidth.ZWidth` as a PNG.

    Grid points simulated stable, marginal and unstable, the simulated boundary ``K_max(B)``,
    the exact limit of the linear loop and Colgate's passivity bound, K over B.

    Raises
    ------
    StudyError
        If the file cannot be written.
    """
    path = Path(path)
    figure = new_figure(6.4, 4.6)
    axes = figure.add_subplot()
    KK, BB = np.meshgrid(result.K, result.B)
    axes.scatter(BB[result.stable], KK[result.stable], s=9, color="tab:green", alpha=0.5,
                 label="stable (simulated)")
    axes.scatter(BB[result.marginal], KK[result.marginal], s=12, facecolors="none",
                 edgecolors="tab:orange", label="marginal (simulated)")
    unstable = ~(result.stable | result.marginal)
    axes.scatter(BB[unstable], KK[unstable], s=9, color="tab:red", marker="x",
                 alpha=0.5, label="unstable (simulated)")
    axes.plot(result.B, result.K_max, color="black", marker="o", markersize=3,
              label="K_max simulated")
    finite = np.isfinite(result.boundary)
    axes.plot(result.B[finite], result.boundary[finite], color="tab:blue", linestyle="--",
              label="exact limit, linear loop")
    axes.plot(result.B, result.bound, color="0.3", linestyle=":",
              label="passivity bound 2(b - |B|)/T")
    u, f = result.axis.unit, result.axis.force_unit
    axes.set_xlabel(f"virtual damping B ({f} s/{u})")
    axes.set_ylabel(f"virtual stiffness K ({f}/{u})")
    axes.set_ylim(0, float(np.max(result.K)) * 1.05)
    axes.set_title(f"Z-width of {result.axis.name} at {1 / result.period_s:g} Hz", fontsize="medium")
    axes.grid(True, alpha=0.3)
    axes.legend(loc="upper left", fontsize="small")
    return save_figure(figure, path, "Z-width", fmt="png", dpi=120)


def posture_figure(azimuths, elevations, angles, smoothed, regions, rows, path: str | Path) -> Path:
    """Write 003's posture map (raw and smoothed, as its Fig. 8) and the Z-width of optimal and
    fixed posture in each region (as its Fig. 12) as one PNG.

    Raises
    ------
    StudyError
        If the file cannot be written.
    """
    path = Path(path)
    figure = new_figure(12.0, 7.0)
    grid = figure.add_gridspec(2, 3)
    extent = [float(np.degrees(azimuths[0])), float(np.degrees(azimuths[-1])),
              float(np.degrees(elevations[0])), float(np.degrees(elevations[-1]))]
    for k, (title, data) in enumerate((("optimal redundant angle", angles),
                                       ("smoothed", smoothed))):
        axes = figure.add_subplot(grid[0, k])
        image = axes.imshow(np.degrees(data), origin="lower", extent=extent, aspect="auto",
                            cmap="coolwarm", vmin=-90, vmax=90)
        for name, (az, el) in regions.items():
            axes.plot(np.degrees(az), np.degrees(el), "ko")
            axes.annotate(f"({name})", (np.degrees(az), np.degrees(el)), xytext=(4, 4),
                          textcoords="offset points")
        axes.set_xlabel("azimuth on the sphere (deg)")
        axes.set_ylabel("elevation (deg)")
        axes.set_title(title, fontsize="medium")
        figure.colorbar(image, ax=axes, label="joint3 (deg)")
    for k, region in enumerate(regions):
        region_zwidth(figure.add_subplot(grid[1, k]), rows, region)
    return save_figure(figure, path, "posture", fmt="png", dpi=110)


def region_zwidth(axes, rows, region: str) -> None:
    """Draw ``K_max`` over B of the optimal and the fixed posture in ``region`` on ``axes``
    (rows ``{region, posture, B, K_max[, K_marginal][, boundary]}``): the stiffnesses judged
    marginal as open circles in the posture's colour, a ``boundary``, the exact limit, dotted."""
    exact = any("boundary" in r for r in rows)
    for posture, style in (("optimal", "-o"), ("fixed", "--s")):
        mine = sorted((r for r in rows if r["region"] == region and r["posture"] == posture),
                      key=lambda r: r["B"])
        line, = axes.plot([r["B"] for r in mine], [r["K_max"] for r in mine], style,
                          markersize=3, label=posture)
        marginal = [(r["B"], k) for r in mine for k in r.get("K_marginal", ())]
        if marginal:
            axes.scatter(*zip(*marginal), s=24, facecolors="none", edgecolors=line.get_color(),
                         label=f"{posture}: marginal")
        if exact:
            axes.plot([r["B"] for r in mine], [r["boundary"] for r in mine], ":", color="0.5")
    axes.set_xlabel("B (N s/m)")
    axes.set_ylabel("K_max (N/m)")
    axes.set_title(f"region ({region})" + ("; dotted: exact limit" if exact else ""),
                   fontsize="medium")
    axes.grid(True, alpha=0.3)
    axes.legend(fontsize="small")


def switching_figure(runs: dict, path: str | Path) -> Path:
    """Write trajectories of 002's switched environments in the ``x2 x3`` plane, one panel per
    run (as its Figs. 4 and 5): ``runs`` maps a title to a
    :class:`~study.stability.switching.SwitchedRun`.

    Raises
    ------
    StudyError
        If the file cannot be written.
    """
    path = Path(path)
    figure = new_figure(3.6 * len(runs), 3.6)
    for i, (title, run) in enumerate(runs.items()):
        axes = figure.add_subplot(1, len(runs), i + 1)
        x2, x3 = run.states[:, 1], run.states[:, 2]
        for regime, color in ((0, "tab:blue"), (1, "tab:orange")):
            mine = np.where(run.regime == regime, x2, np.nan)
            axes.plot(mine, x3, color=color, linewidth=0.8, label="A" if regime == 0 else "B")
        limit = min(float(np.nanmax(np.abs(run.states[:, 1:]))), 1e3) * 1.05
        axes.set_xlim(-limit, limit)
        axes.set_ylim(-limit, limit)
        axes.set_xlabel("x2 (spring force, N)")
        axes.set_ylabel("x3 (mass velocity, m/s)")
        axes.set_title(f"{title}\nmissed {run.missed_switches}, max |x| {run.max_norm:.3g}",
                       fontsize="small")
        axes.grid(True, alpha=0.3)
        axes.legend(fontsize="small")
    return save_figure(figure, path, "switching", fmt="png", dpi=110)
