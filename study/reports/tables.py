"""The built-in analysis methods' files and report sections: the ANOVA's publication table
(Markdown, LaTeX and CSV) and figures, the post-hoc comparisons as Markdown."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from study.reports.markdown import md_escape, pipe_table
from study.stats.anova import AnovaResult
from study.stats.options import PosthocOptions, RmAnovaOptions
from study.stats.posthoc import PosthocResult, comparison_cells, simple_effect_cells
from study.stats.publish import TABLE_FILES, publication_table, to_csv, to_latex, to_markdown
from study.stats.tables import ALPHA

__all__ = ["write_tables", "anova_files", "anova_markdown", "posthoc_markdown"]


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


def anova_files(results: Sequence[AnovaResult], folder: Path, options: RmAnovaOptions,
                formats: Sequence[str] = ("png",)) -> list[Path]:
    """The ANOVA's files in a run folder: its publication table (:func:`write_tables`) and
    figures (:func:`study.reports.figures.plot_run`, into ``folder/figures``), p-values
    corrected as ``options.correction`` says."""
    from study.reports.figures import plot_run  # (matplotlib: only when figures are drawn)

    written = write_tables(results, folder, correction=options.correction)
    return written + plot_run(folder, results, Path(folder) / "figures", formats,
                              correction=options.correction)


def anova_markdown(results: Sequence[AnovaResult], options: RmAnovaOptions) -> str:
    """The ANOVA's section of ``report.md``: its publication table in Markdown."""
    return to_markdown(publication_table(results, correction=options.correction))


def posthoc_markdown(results: Sequence[PosthocResult], options: PosthocOptions) -> str:
    """The post-hoc section of ``report.md``: one pipe table per family of comparisons, as
    :func:`study.stats.posthoc.posthoc_table` shows it in the terminal."""
    if not results:
        return (f"No effect of the ANOVA reached p < {options.alpha:g}: nothing to follow "
                "up.\n")
    lines: list[str] = []
    for r in results:
        title = f"Pairwise comparisons of {r.factor} on {r.dv}"
        if r.by:
            title += f" at each level of {' x '.join(r.by)}"
        headers, rows = comparison_cells(r)
        notes = [*r.notes, f"n = {r.n_subjects} subjects", f"* p adj < {ALPHA:g}"]
        lines += [f"**{md_escape(title)}**", "",
                  *pipe_table([md_escape(h) for h in headers],
                              [[md_escape(c) for c in row] for row in rows],
                              left=len(r.by) + 1),
                  "", f"*Note.* {md_escape('; '.join(notes))}", ""]
        if r.simple_effects is not None:
            headers, rows = simple_effect_cells(r)
            lines += [f"**{md_escape(f'Simple effects of {r.factor} on {r.dv}')}** (one-way "
                      "repeated-measures ANOVA per level)", "",
                      *pipe_table([md_escape(h) for h in headers],
                                  [[md_escape(c) for c in row] for row in rows],
                                  left=len(r.by)), ""]
    return "\n".join(lines)
