"""The power curve of a power analysis, drawn to a PNG file."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from study.reports.canvas import new_figure, save_figure
from study.stats.checks import CORRECTION_NAMES
from study.stats.power import TARGET_POWER, PowerResult

__all__ = ["power_curve"]


def power_curve(result: PowerResult, path: str | Path) -> Path:
    """Plot power against sample size, one line per effect, into a PNG file.

    Parameters
    ----------
    result : PowerResult
        Result of :func:`design_power`.
    path : str or pathlib.Path
        File to write (PNG, whatever the suffix); its folder must exist.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    StudyError
        If the file cannot be written.

    Notes
    -----
    Each line carries a band of +-1.96 Monte-Carlo standard errors; dashed and dotted
    horizontal lines mark :data:`TARGET_POWER` and ``alpha`` (the power of a null
    effect). Rendering uses matplotlib's Agg canvas and leaves pyplot's state alone.
    """
    path = Path(path)
    figure = new_figure(6.4, 4.2)
    axes = figure.add_subplot()
    frame = result.to_frame()
    order = np.argsort(result.ns)
    ns = np.asarray(result.ns)[order]
    for effect in result.effects:
        power = frame.loc[effect, "power"].to_numpy()[order]
        se = frame.loc[effect, "se"].to_numpy()[order]
        (line,) = axes.plot(ns, power, marker="o", label=effect)
        axes.fill_between(ns, power - 1.96 * se, power + 1.96 * se, color=line.get_color(),
                          alpha=0.2, linewidth=0)
    axes.axhline(TARGET_POWER, color="0.4", linestyle="--", linewidth=1,
                 label=f"power {TARGET_POWER:g}")
    axes.axhline(result.alpha, color="0.4", linestyle=":", linewidth=1,
                 label=f"alpha {result.alpha:g}")
    axes.set_xlabel("participants (n)")
    axes.set_ylabel("power")
    axes.set_ylim(0, 1.02)
    axes.set_xticks(ns)
    described = result.source or f"{result.design}, sd = {result.sd:g}, r = {result.r:g}"
    axes.set_title(f"{described}\n{CORRECTION_NAMES[result.correction]}, {result.sims} sims",
                   fontsize="medium")
    axes.grid(True, alpha=0.3)
    axes.legend(loc="lower right", fontsize="small")
    return save_figure(figure, path, "power curve", fmt="png", dpi=120)
