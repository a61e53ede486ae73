"""Where the ``study`` command prints: stdout and stderr consoles of a width that cuts no
table cell when the output goes to a file or a pipe, and errors kept to one line. Shared by the
command families (``study.cli``, ``study.cli.logs``, ``study.cli.stability``)."""

from __future__ import annotations

import os
import sys
import unicodedata
from typing import Any

from rich.console import Console

__all__ = ["PIPE_WIDTH"]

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
