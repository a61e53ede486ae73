"""The publication table of a run's analyses written to files: Markdown, LaTeX and CSV."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from study.stats.anova import AnovaResult
from study.stats.publish import TABLE_FILES, publication_table, to_csv, to_latex, to_markdown
from study.stats.tables import ALPHA

__all__ = ["write_tables"]


def write_tables(
    results: Sequence[AnovaResult],
    folder: Path,
    *,
    alpha: float = ALPHA,
    correction: str = "none",
) -> list[Path]:
    """Write the publication table of some analyses as Markdown, LaTeX and CSV.

    Parameters
    ----------
    results : sequence of AnovaResult
        One analysis per dependent variable.
    folder : path
        Output folder, created if missing.
    alpha, correction
        As for :func:`publication_table`.

    Returns
    -------
    list of pathlib.Path
        ``folder/anova_table.md``, ``folder/anova_table.tex`` and
        ``folder/anova_table.csv`` (see :data:`TABLE_FILES`), overwritten if present,
        UTF-8 encoded.

    Raises
    ------
    ValueError, DataError
        As for :func:`publication_table`.
    """
    table = publication_table(results, alpha=alpha, correction=correction)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, render in zip(TABLE_FILES, (to_markdown, to_latex, to_csv)):
        path = folder / name
        path.write_text(render(table), encoding="utf-8", newline="\n")
        paths.append(path)
    return paths
