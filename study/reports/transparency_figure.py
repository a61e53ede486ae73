"""The Bode figure of transparency transfer functions, as 001's Fig. 7."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from study.reports.canvas import new_figure, save_figure
from study.stability.transparency import BAND_DB, PUBLISHED_BANDWIDTH_HZ, TransparencyEstimate

__all__ = ["bode_figure"]


def bode_figure(curves: Mapping[str, TransparencyEstimate], path: str | Path,
                title: str = "Transparency G_T = F_M / F_D") -> Path:
    """Write magnitude (dB) and phase (degrees) of each estimate over frequency (log axis): the
    bins the coherence trusts solid, the others faint; the +-3 dB band shaded, each curve's
    bandwidth marked and 001's 7 and 35 Hz as dashed lines.

    Raises
    ------
    StudyError
        If the file cannot be written.
    """
    path = Path(path)
    figure = new_figure(7.5, 6.0)
    magnitude, phase = figure.subplots(2, 1, sharex=True)
    magnitude.axhspan(-BAND_DB, BAND_DB, color="0.9", zorder=0)
    for label, estimate in curves.items():
        band = ((estimate.frequency_hz >= estimate.band_hz[0])
                & (estimate.frequency_hz <= estimate.band_hz[1]))
        f = estimate.frequency_hz[band]
        trusted = estimate.trusted[band]
        m = estimate.magnitude_db[band]
        p = estimate.phase_deg[band]
        at_least = ">= " if estimate.direction == "coherence" else ""
        line, = magnitude.plot(f, np.where(trusted, m, np.nan), linewidth=1.2,
                               label=f"{label}: {at_least}{estimate.bandwidth_hz:.1f} Hz")
        magnitude.plot(f, m, color=line.get_color(), linewidth=0.6, alpha=0.3)
        phase.plot(f, np.where(trusted, p, np.nan), color=line.get_color(), linewidth=1.2)
        phase.plot(f, p, color=line.get_color(), linewidth=0.6, alpha=0.3)
        if np.isfinite(estimate.bandwidth_hz):
            magnitude.axvline(estimate.bandwidth_hz, color=line.get_color(), linewidth=0.8,
                              linestyle=":")
    for name, value in PUBLISHED_BANDWIDTH_HZ.items():
        magnitude.axvline(value, color="k", linewidth=0.7, linestyle="--")
        magnitude.annotate(f"001 {name}: {value:g} Hz", (value, 0.98), rotation=90,
                           xycoords=("data", "axes fraction"), va="top", ha="right",
                           fontsize="x-small")
    magnitude.set_xscale("log")
    magnitude.set_ylabel("|G_T| (dB)")
    magnitude.set_ylim(-30, 20)
    magnitude.set_title(title, fontsize="medium")
    magnitude.grid(True, which="both", alpha=0.3)
    magnitude.legend(fontsize="small", loc="lower left")
    phase.set_ylabel("phase (deg)")
    phase.set_xlabel("frequency (Hz)")
    phase.grid(True, which="both", alpha=0.3)
    return save_figure(figure, path, "transparency", fmt="png", dpi=110)
