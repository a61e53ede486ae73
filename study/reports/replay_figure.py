"""The figure of logged against replayed motion (``study logs replay --plot``)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from study.reports.canvas import new_figure, save_figure

__all__ = ["replay_figure"]

_MAX_PANELS = 6


def replay_figure(tracks: Sequence, path: str | Path) -> Path:
    """Write up to six replayed trials (:class:`~study.run.compare.ReplayTrack`) beside their
    logs: the path in the task's plane (along, up) for a planar task, else the position over
    time; the log laid onto the task dashed, the replayed handle solid.

    Raises
    ------
    StudyError
        If the file cannot be written.
    """
    shown = list(tracks)[:_MAX_PANELS]
    columns = min(3, len(shown))
    rows = -(-len(shown) // columns)
    figure = new_figure(3.4 * columns, 2.9 * rows)
    axes = figure.subplots(rows, columns, squeeze=False)
    for ax in axes.ravel()[len(shown):]:
        ax.set_visible(False)
    for ax, track in zip(axes.ravel(), shown):
        label = (f"{track.participant} trial {track.trial} ({track.condition})\n"
                 f"log {track.person} trial {track.logged_trial}: "
                 f"RMS {1e3 * track.rms_error_m:.2g} mm")
        if len(track.axes) >= 2:
            ax.plot(1e3 * track.logged_m[:, 0], 1e3 * track.logged_m[:, 1], "--", color="0.4",
                    linewidth=1.2, label="log, laid onto the task")
            ax.plot(1e3 * track.replayed_m[:, 0], 1e3 * track.replayed_m[:, 1], color="C0",
                    linewidth=1.0, label="replayed handle")
            ax.set_xlabel(f"{track.axes[0]} (mm)")
            ax.set_ylabel(f"{track.axes[1]} (mm)")
            ax.set_aspect("equal", adjustable="datalim")
        else:
            ax.plot(track.time_s, 1e3 * track.logged_m[:, 0], "--", color="0.4", linewidth=1.2,
                    label="log, laid onto the task")
            ax.plot(track.time_s, 1e3 * track.replayed_m[:, 0], color="C0", linewidth=1.0,
                    label="replayed handle")
            ax.set_xlabel("time (s)")
            ax.set_ylabel(f"{track.axes[0]} from the start (mm)")
        ax.set_title(label, fontsize="x-small")
        ax.grid(True, alpha=0.3)
    axes.ravel()[0].legend(fontsize="x-small", loc="best")
    return save_figure(figure, Path(path), "replay", fmt="png", dpi=150)
