"""Where every figure of the platform is drawn and written: a matplotlib figure on the Agg
canvas (no window, no pyplot state), and one writer that leaves no date in the file (a rerun
gives the same bytes) and turns a disk that refuses the file into a one-line error."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from study.errors import StudyError

__all__ = ["new_figure", "save_figure"]

_NO_DATE = {"svg": {"Date": None}, "pdf": {"CreationDate": None}}
"""Metadata that drops the time stamp of each format that would write one (PNG writes none)."""


def new_figure(width: float, height: float, *, dpi: float | None = None, rows: int | None = None,
               cols: int = 1, **subplots: Any) -> Any:
    """A figure of ``width`` x ``height`` inches with constrained layout on the Agg canvas.

    Returns the figure, or with ``rows`` given, ``(figure, axes)`` with the ``rows`` x ``cols``
    grid of axes (a 2-D array; ``subplots`` go to :meth:`~matplotlib.figure.Figure.subplots`).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width, height), dpi=dpi, layout="constrained")
    FigureCanvasAgg(figure)
    if rows is None:
        return figure
    return figure, figure.subplots(rows, cols, squeeze=False, **subplots)


def save_figure(figure: Any, path: str | Path, what: str, *, fmt: str | None = None,
                dpi: float | None = None) -> Path:
    """Write ``figure`` to ``path`` in format ``fmt`` (default: the path's suffix) at ``dpi``
    (default: the figure's).

    Raises
    ------
    StudyError
        If the file cannot be written, naming ``what`` the figure shows and the path.
    """
    path = Path(path)
    fmt = fmt or path.suffix.lstrip(".").lower() or "png"
    try:
        figure.savefig(path, format=fmt, metadata=_NO_DATE.get(fmt),
                       **({"dpi": dpi} if dpi is not None else {}))
    except OSError as exc:
        raise StudyError(f"cannot write the {what} figure to {path}: "
                         f"{exc.strerror or exc}") from None
    return path
