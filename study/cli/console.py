"""Where the ``study`` command prints: stdout and stderr consoles of a width that cuts no
table cell when the output goes to a file or a pipe, errors kept to one line, and the one way a
command prints its result, as JSON with ``--json`` or else as tables (:func:`emit`). Shared by
every command of :mod:`study.cli`."""

from __future__ import annotations

import json
import math
import os
import sys
import unicodedata
from typing import Any, Callable

from rich.console import Console, RenderableType

__all__ = ["PIPE_WIDTH", "emit", "print_json"]

PIPE_WIDTH = 1000
"""Width of the output when it goes to a file or a pipe (and ``COLUMNS`` is not set): wide
enough that no table cell is cut to an ellipsis; a terminal keeps its own width."""


def _width(stream: Any) -> int | None:
    """The console width for ``stream``: its own for a terminal or with ``COLUMNS``, else
    :data:`PIPE_WIDTH`."""
    try:
        terminal = stream.isatty()
    except (AttributeError, ValueError):
        terminal = False
    return None if terminal or os.environ.get("COLUMNS") else PIPE_WIDTH


_out = Console(highlight=False, soft_wrap=True, emoji=False, width=_width(sys.stdout))
_err = Console(stderr=True, highlight=False, soft_wrap=True, emoji=False,
               width=_width(sys.stderr))


def _one_line(text: str) -> str:
    """``text`` with its control characters escaped (``\\n``, ``\\x1b``, ...): an error is one
    line, whatever a key or value it quotes from the input holds."""
    return "".join(repr(c)[1:-1] if unicodedata.category(c) == "Cc" else c for c in text)


def _finite(value: Any) -> Any:
    """``value`` with every NaN and infinity (which JSON cannot write) as None."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def print_json(data: Any, *, default: Callable[[Any], Any] | None = None) -> None:
    """``data`` on stdout as strict JSON indented by two spaces: a NaN or an infinity (an
    undefined statistic) is ``null``; ``default`` as :func:`json.dumps` takes it, for values
    JSON has no type for."""
    print(json.dumps(_finite(data), indent=2, default=default, allow_nan=False))


def emit(as_json: bool, data: Any, *renderables: RenderableType,
         default: Callable[[Any], Any] | None = None) -> int:
    """A command's result on stdout: ``data`` as JSON (:func:`print_json`) if ``as_json``,
    else ``renderables`` one after the other (tables; a string is read as rich markup, a
    :class:`rich.text.Text` as it is).

    Returns
    -------
    int
        0, the command's exit code.
    """
    if as_json:
        print_json(data, default=default)
    else:
        for renderable in renderables:
            _out.print(renderable)
    return 0
