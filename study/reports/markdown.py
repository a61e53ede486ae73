"""Markdown for the reports: padded pipe tables and escaped text."""

from __future__ import annotations

__all__ = ["md_escape", "pipe_table"]


def md_escape(text: str) -> str:
    """``text`` with Markdown's emphasis, table and escape characters escaped."""
    for char in ("\\", "*", "|", "_"):
        text = text.replace(char, "\\" + char)
    return text


def pipe_table(header: list[str], rows: list[list[str]], left: int = 1) -> list[str]:
    """A padded GitHub pipe table (its lines); the first ``left`` columns left-aligned, the
    others right-aligned. Cells are written as given (escape them first)."""
    widths = [max(4, *(len(r[i]) for r in [header, *rows])) for i in range(len(header))]

    def line(cells: list[str]) -> str:
        return "| " + " | ".join(c.ljust(w) if i < left else c.rjust(w)
                                 for i, (c, w) in enumerate(zip(cells, widths))) + " |"

    rule = "| " + " | ".join(":" + "-" * (w - 1) if i < left else "-" * (w - 1) + ":"
                             for i, w in enumerate(widths)) + " |"
    return [line(header), rule, *(line(r) for r in rows)]
