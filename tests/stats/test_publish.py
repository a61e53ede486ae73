"""Tests of the publication tables (study.stats.publish)."""

from __future__ import annotations

import io
import math
import re
from collections import namedtuple
from typing import NamedTuple

import numpy as np
import pandas as pd
import pytest

from study.errors import DataError
from study.stats.anova import AnovaResult, Effect
from study.stats.publish import (
    TABLE_FILES,
    format_f,
    format_p_value,
    publication_table,
    to_csv,
    to_latex,
    to_markdown,
)
from study.reports.tables import write_tables

nan = math.nan


def result(dv: str, effects, *, within=("A", "B"), n_subjects: int = 12) -> AnovaResult:
    """An AnovaResult built by hand; ``effects`` are Effect-like rows."""
    return AnovaResult(
        dv=dv,
        within=tuple(within),
        subject="participant",
        n_subjects=n_subjects,
        levels={"A": ("lo", "hi"), "B": ("x", "y", "z")},
        replicates=(1, 1),
        effects=tuple(effects),
    )


def small_results() -> list[AnovaResult]:
    """A 2 x 3 design, two dependent variables."""
    return [
        result("rt", [
            Effect("A", 1, 11, 4.9, 0.048, 2.5, 5.6),
            Effect("B", 2, 22, 30.0, 1e-6, 10.0, 3.7),
            Effect("A:B", 2, 22, 0.8, 0.46, 0.4, 5.5),
        ]),
        result("errors", [
            Effect("A", 1, 11, 0.0123, 0.913, 0.1, 9.0),
            Effect("B", 2, 22, 3.1, 0.0649, 3.0, 10.6),
            Effect("A:B", 2, 22, nan, nan, 0.0, 0.0),
        ]),
    ]


NOTE = (
    "Repeated-measures within-subject ANOVA, n = 12 subjects. Significant effects "
    "(p < 0.05) are in bold and followed by a *. Degrees of freedom of F: A (1, 11); "
    "B (2, 22); A × B (2, 22)."
)

MARKDOWN = (
    "| Dependent variable |        A F |   A p |         B F |   B p | A × B F | A × B p |\n"
    "| :----------------- | ---------: | ----: | ----------: | ----: | ------: | ------: |\n"
    "| rt                 | **4.90**\\* | 0.048 | **30.00**\\* | <.001 |    0.80 |    0.46 |\n"
    "| errors             |      0.012 |  0.91 |        3.10 | 0.065 |     n/a |     n/a |\n"
    "\n"
    "*Note.* " + NOTE.replace("*", "\\*") + "\n"
)

LATEX = (
    "% " + NOTE + "\n"
    "\\begin{tabular}{l rr rr rr}\n"
    "\\toprule\n"
    "& \\multicolumn{2}{c}{A} & \\multicolumn{2}{c}{B} & \\multicolumn{2}{c}{A $\\times$ B} \\\\\n"
    "\\cmidrule(lr){2-3} \\cmidrule(lr){4-5} \\cmidrule(lr){6-7}\n"
    "Dependent variable & $F$ & $p$ & $F$ & $p$ & $F$ & $p$ \\\\\n"
    "\\midrule\n"
    "rt & \\textbf{4.90}* & 0.048 & \\textbf{30.00}* & $<$.001 & 0.80 & 0.46 \\\\\n"
    "errors & 0.012 & 0.91 & 3.10 & 0.065 & n/a & n/a \\\\\n"
    "\\bottomrule\n"
    "\\end{tabular}\n"
)


# ----------------------------------------------------------------------------- numbers


@pytest.mark.parametrize(
    ("value", "text"),
    [
        # F values of Table 3 of the source paper.
        (1.14, "1.14"), (5.25, "5.25"), (3.17, "3.17"), (5.38, "5.38"), (0.015, "0.015"),
        (3.83, "3.83"), (0.14, "0.14"), (8.86, "8.86"), (0.008, "0.008"), (1.31, "1.31"),
        (0.054, "0.054"), (0.048, "0.048"), (0.31, "0.31"), (1.98, "1.98"),
        (1.0, "1.00"), (123.456, "123.46"), (0.9996, "1.00"), (0.0004, "0.000"), (0.0, "0.000"),
        (nan, "n/a"),
    ],
)
def test_format_f(value: float, text: str) -> None:
    assert format_f(value) == text


@pytest.mark.parametrize(
    ("p", "text"),
    [
        # p values of Table 3 (the paper prints 0.936 once; two decimals above 0.1 here).
        (0.31, "0.31"), (0.048, "0.048"), (0.11, "0.11"), (0.046, "0.046"), (0.90, "0.90"),
        (0.082, "0.082"), (0.72, "0.72"), (0.016, "0.016"), (0.936, "0.94"), (0.28, "0.28"),
        (0.0996, "0.10"), (0.0949, "0.095"), (0.001, "0.001"), (0.000999, "<.001"),
        (0.0, "<.001"), (1.0, "1.00"), (nan, "n/a"),
    ],
)
def test_format_p_value(p: float, text: str) -> None:
    assert format_p_value(p) == text


@pytest.mark.parametrize(
    ("p", "alpha", "text"),
    [
        (0.0496, 0.05, "0.0496"),   # "0.050" next to a significance mark would contradict it
        (0.04996, 0.05, "0.04996"),
        (0.0504, 0.05, "0.050"),    # not significant, and 0.050 is not below 0.05
        (0.05, 0.05, "0.050"),
        (0.0996, 0.1, "0.0996"),
        (0.048, 0.05, "0.048"),
    ],
)
def test_format_p_value_never_contradicts_alpha(p: float, alpha: float, text: str) -> None:
    assert format_p_value(p, alpha) == text
    assert (float(text) < alpha) == (p < alpha)


# ----------------------------------------------------------------------------- the table


def test_table_layout() -> None:
    table = publication_table(small_results())
    assert list(table.index) == ["rt", "errors"]
    assert table.index.name == "dv"
    assert isinstance(table.columns, pd.MultiIndex)
    assert table.columns.names == ["effect", "statistic"]
    assert list(table.columns) == [
        ("A", "F"), ("A", "p"), ("B", "F"), ("B", "p"), ("A:B", "F"), ("A:B", "p"),
    ]
    assert table.loc["rt", ("B", "F")] == 30.0
    assert table.loc["errors", ("B", "p")] == 0.0649
    assert math.isnan(table.loc["errors", ("A:B", "F")])
    assert table.attrs == {"alpha": 0.05, "correction": "none", "note": NOTE}


def test_markdown_exact() -> None:
    assert to_markdown(publication_table(small_results())) == MARKDOWN


def test_latex_exact() -> None:
    assert to_latex(publication_table(small_results())) == LATEX


def table3_results() -> list[AnovaResult]:
    """Table 3 of the source paper: a 2 x 2 x 2 design, realism and perceived load."""
    names = ["mu1", "mu2", "mu3", "mu1:mu2", "mu1:mu3", "mu2:mu3", "mu1:mu2:mu3"]
    realism = [(1.14, 0.31), (5.25, 0.048), (3.17, 0.11), (5.38, 0.046), (0.015, 0.90),
               (3.83, 0.082), (0.14, 0.72)]
    load = [(8.86, 0.016), (0.008, 0.936), (1.31, 0.28), (0.054, 0.82), (0.048, 0.83),
            (0.31, 0.59), (1.98, 0.19)]
    return [
        result(dv, [Effect(n, 1, 9, f, p, 1.0, 1.0) for n, (f, p) in zip(names, rows)],
               within=("mu1", "mu2", "mu3"), n_subjects=10)
        for dv, rows in (("Realism", realism), ("Perceived Load", load))
    ]


def markdown_rows(text: str) -> list[list[str]]:
    lines = [line for line in text.splitlines() if line.startswith("|")]
    return [[cell.strip() for cell in line.strip("|").split(" | ")] for line in lines]


def test_table3_of_the_paper() -> None:
    rows = markdown_rows(to_markdown(publication_table(table3_results())))
    assert rows[0] == [
        "Dependent variable", "mu1 F", "mu1 p", "mu2 F", "mu2 p", "mu3 F", "mu3 p",
        "mu1 × mu2 F", "mu1 × mu2 p", "mu1 × mu3 F", "mu1 × mu3 p",
        "mu2 × mu3 F", "mu2 × mu3 p", "mu1 × mu2 × mu3 F", "mu1 × mu2 × mu3 p",
    ]
    assert rows[2] == ["Realism", "1.14", "0.31", "**5.25**\\*", "0.048", "3.17", "0.11",
                       "**5.38**\\*", "0.046", "0.015", "0.90", "3.83", "0.082", "0.14",
                       "0.72"]
    assert rows[3] == ["Perceived Load", "**8.86**\\*", "0.016", "0.008", "0.94", "1.31",
                       "0.28", "0.054", "0.82", "0.048", "0.83", "0.31", "0.59", "1.98",
                       "0.19"]


@pytest.mark.parametrize("alpha", [0.01, 0.05, 0.1])
def test_bold_exactly_where_p_below_alpha(alpha: float) -> None:
    ps = [0.0099, 0.01, 0.0499, 0.05, 0.0501, 0.0999, 0.1, 0.5, nan]
    results = [
        result(f"dv{i}", [Effect("A", 1, 11, 3.0 + i, p, 1.0, 1.0)], within=("A",))
        for i, p in enumerate(ps)
    ]
    table = publication_table(results, alpha=alpha)
    rows = markdown_rows(to_markdown(table))[2:]
    latex_rows = [line for line in to_latex(table).splitlines() if line.startswith("dv")]
    csv = pd.read_csv(io.StringIO(to_csv(table)), index_col="dv", keep_default_na=False)
    for p, row, latex_row, marked in zip(ps, rows, latex_rows, csv["significant"]):
        significant = p < alpha
        assert row[1].startswith("**") == significant
        assert row[1].endswith("**\\*") == significant
        assert ("**" in row[2] or "*" in row[2]) is False
        assert ("\\textbf{" in latex_row) == significant
        assert latex_row.count("*") == int(significant)
        assert marked == ("A" if significant else "")


def test_effects_only_some_results_have() -> None:
    results = [
        result("one", [Effect("A", 1, 11, 2.0, 0.2, 1, 1)], within=("A",)),
        result("two", [Effect("A", 1, 11, 3.0, 0.1, 1, 1), Effect("B", 2, 22, 9.0, 0.001, 1, 1)]),
    ]
    table = publication_table(results)
    assert list(table.columns.get_level_values(0).unique()) == ["A", "B"]
    assert math.isnan(table.loc["one", ("B", "F")])
    assert markdown_rows(to_markdown(table))[2][3:] == ["n/a", "n/a"]


# ----------------------------------------------------------------------------- corrections


class SphericityEffect(NamedTuple):
    """An Effect with the sphericity fields of a newer analysis."""

    effect: str
    df1: int
    df2: int
    F: float
    p: float
    ss: float
    ss_error: float
    eps_gg: float
    p_gg: float
    eps_hf: float
    p_hf: float


def corrected_results() -> list[AnovaResult]:
    return [result("rt", [
        SphericityEffect("A", 1, 11, 4.9, 0.048, 1, 1, 1.0, 0.048, 1.0, 0.048),
        SphericityEffect("B", 2, 22, 3.6, 0.044, 1, 1, 0.6, 0.081, 0.7, 0.07),
        SphericityEffect("A:B", 2, 22, 4.0, 0.03, 1, 1, 0.9, 0.0402, 1.0, 0.03),
    ])]


@pytest.mark.parametrize(("correction", "ps", "label", "name"), [
    ("gg", [0.048, 0.081, 0.0402], "GG", "Greenhouse-Geisser"),
    ("hf", [0.048, 0.07, 0.03], "HF", "Huynh-Feldt"),
])
def test_corrected_p(correction: str, ps: list[float], label: str, name: str) -> None:
    table = publication_table(corrected_results(), correction=correction)
    assert list(table.xs("p", axis=1, level="statistic").loc["rt"]) == ps
    assert list(table.xs("F", axis=1, level="statistic").loc["rt"]) == [4.9, 3.6, 4.0]
    assert table.attrs["correction"] == correction
    assert f"{name} corrected" in table.attrs["note"]

    markdown = to_markdown(table)
    assert markdown_rows(markdown)[0][2] == f"A p ({label})"
    assert f"{name} corrected" in markdown
    assert "\\mathrm{" + label + "}" in to_latex(table)
    header = to_csv(table).splitlines()[0]
    pc = f"p_{correction}"
    assert header == f"dv,A F,A {pc},B F,B {pc},A:B F,A:B {pc},significant"
    # B is significant uncorrected (0.044) but not after correction.
    assert markdown_rows(markdown)[2][3] == "3.60"


def test_correction_without_corrected_p() -> None:
    bare = namedtuple("BareEffect", Effect._fields[:7])  # an effect without p_gg / p_hf
    one_df = [result("rt", [bare("A", 1, 11, 4.9, 0.048, 1, 1)], within=("A",))]
    # One numerator degree of freedom: sphericity holds, the corrected p is p.
    assert publication_table(one_df, correction="gg").loc["rt", ("A", "p")] == 0.048
    two_df = [result("rt", [bare("B", 2, 22, 3.6, 0.044, 1, 1)], within=("B",))]
    with pytest.raises(DataError, match="Greenhouse-Geisser"):
        publication_table(two_df, correction="gg")
    assert publication_table(two_df).loc["rt", ("B", "p")] == 0.044


# ----------------------------------------------------------------------------- errors


@pytest.mark.parametrize("kwargs", [{"alpha": 0}, {"alpha": 1.5}, {"correction": "bonferroni"}])
def test_invalid_arguments(kwargs) -> None:
    with pytest.raises(ValueError):
        publication_table(small_results(), **kwargs)


def test_invalid_results() -> None:
    with pytest.raises(DataError, match="no ANOVA results"):
        publication_table([])
    with pytest.raises(DataError, match="more than once"):
        publication_table(small_results() * 2)


def test_writers_reject_other_frames() -> None:
    with pytest.raises(ValueError, match="publication table"):
        to_markdown(pd.DataFrame({"A F": [1.0], "A p": [0.5]}))


# ----------------------------------------------------------------------------- LaTeX


def check_latex_structure(text: str, n_effects: int, n_rows: int) -> None:
    """Structural check of a tabular without a TeX installation."""
    body = "\n".join(line for line in text.splitlines() if not line.startswith("%"))
    unescaped = re.sub(r"\\[{}&%$#_]", "", body)
    depth = 0
    for char in unescaped:
        depth += {"{": 1, "}": -1}.get(char, 0)
        assert depth >= 0, "a } closes nothing"
    assert depth == 0, "unbalanced braces"
    assert unescaped.count("$") % 2 == 0, "unbalanced math mode"
    assert body.count("\\begin{tabular}") == 1 and body.count("\\end{tabular}") == 1
    lines = body.splitlines()
    assert lines[0] == "\\begin{tabular}{l" + " rr" * n_effects + "}"
    assert lines[-1] == "\\end{tabular}"
    order = [lines.index(rule) for rule in ("\\toprule", "\\midrule", "\\bottomrule")]
    assert order == sorted(order)
    rows = [line for line in lines if line.endswith("\\\\")]
    assert len(rows) == 2 + n_rows  # two header rows
    body_rows = lines[order[1] + 1:order[2]]
    assert len(body_rows) == n_rows
    for row in rows[1:]:
        assert len(re.split(r"(?<!\\)&", row)) == 1 + 2 * n_effects
    spans = re.findall(r"\\multicolumn\{(\d+)\}", rows[0])
    cells = len(re.split(r"(?<!\\)&", rows[0]))
    assert cells - len(spans) + sum(map(int, spans)) == 1 + 2 * n_effects


def test_latex_structure() -> None:
    check_latex_structure(to_latex(publication_table(small_results())), 3, 2)
    check_latex_structure(to_latex(publication_table(table3_results())), 7, 2)


def test_latex_escapes_text() -> None:
    results = [result("felt_stiffness & 50% {N/m}", [
        Effect("A_1", 1, 11, 4.9, 0.0004, 1, 1),
        Effect("B#", 2, 22, 1.0, 0.4, 1, 1),
        Effect("A_1:B#", 2, 22, 1.0, 0.4, 1, 1),
    ])]
    text = to_latex(publication_table(results))
    check_latex_structure(text, 3, 1)
    assert "felt\\_stiffness \\& 50\\% \\{N/m\\} & \\textbf{4.90}* & $<$.001" in text
    assert "\\multicolumn{2}{c}{A\\_1 $\\times$ B\\#}" in text


# ----------------------------------------------------------------------------- CSV and files


def test_csv_round_trip() -> None:
    table = publication_table(small_results())
    text = to_csv(table)
    assert text.splitlines()[0] == "dv,A F,A p,B F,B p,A:B F,A:B p,significant"
    back = pd.read_csv(io.StringIO(text), index_col="dv", keep_default_na=False,
                       na_values=[""])
    assert list(back.index) == ["rt", "errors"]
    numbers = back.drop(columns="significant")
    flat = table.copy()
    flat.columns = [f"{effect} {stat}" for effect, stat in table.columns]
    np.testing.assert_array_equal(numbers.to_numpy(), flat.to_numpy())
    assert list(numbers.columns) == list(flat.columns)
    assert back["significant"].fillna("").tolist() == ["A;B", ""]


def test_write_tables(tmp_path) -> None:
    folder = tmp_path / "run" / "tables"
    paths = write_tables(small_results(), folder)
    assert paths == [folder / name for name in TABLE_FILES]
    assert [p.name for p in paths] == ["anova_table.md", "anova_table.tex", "anova_table.csv"]
    table = publication_table(small_results())
    assert paths[0].read_text(encoding="utf-8") == MARKDOWN
    assert paths[1].read_text(encoding="utf-8") == LATEX
    assert paths[2].read_text(encoding="utf-8") == to_csv(table)
    write_tables(small_results(), folder, alpha=0.01)  # overwrites
    assert "**4.90**" not in paths[0].read_text(encoding="utf-8")
