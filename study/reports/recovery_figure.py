"""The scatter figure of parameter recovery (``study logs recover --plot``)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from study.reports.canvas import new_figure, save_figure

__all__ = ["recovery_figure"]


def recovery_figure(traits: Sequence, path: str | Path) -> Path:
    """Write one panel per trait (:class:`~study.run.recover.TraitRecovery`): fitted against
    true value per participant, the identity line, and the trait's bias, RMS error and
    correlation.

    Raises
    ------
    StudyError
        If the file cannot be written.
    """
    shown = list(traits)
    columns = min(4, max(len(shown), 1))
    rows = max(-(-len(shown) // columns), 1)
    figure = new_figure(3.0 * columns, 2.9 * rows)
    axes = figure.subplots(rows, columns, squeeze=False)
    for ax in axes.ravel()[len(shown):]:
        ax.set_visible(False)
    for ax, trait in zip(axes.ravel(), shown):
        ax.scatter(trait.true, trait.fitted, s=14, color="C0")
        both = np.concatenate([trait.true, trait.fitted])
        lo, hi = float(both.min()), float(both.max())
        pad = 0.05 * (hi - lo or 1.0)
        ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], color="0.5", linewidth=0.8)
        ax.set_title(f"{trait.trait}\nbias {trait.bias:.3g}, RMS {trait.rms_error:.3g}, "
                     f"r {trait.correlation:.2f}", fontsize="x-small")
        ax.set_xlabel("true", fontsize="small")
        ax.set_ylabel("fitted", fontsize="small")
        ax.grid(True, alpha=0.3)
    return save_figure(figure, Path(path), "recovery", fmt="png", dpi=130)
