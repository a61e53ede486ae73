"""Tests of the post-hoc pairwise comparisons (study.stats.posthoc).

Independent references:

- scipy.stats.ttest_rel on per-subject means computed here with pandas (t, p, df, CI);
- statsmodels' multipletests (Holm and Bonferroni adjustment);
- statsmodels' AnovaRM on the data of one ``by`` level (simple-effect F tests);
- hand-written formulas of Lakens (2013) for d_z and g_av;
- published outputs: R's ``t.test(paired = TRUE)`` on the ``sleep`` data (the example of
  ``?t.test``), the worked movie-rating example of Lakens (2013), and JASP's t values for
  the marginal means of pingouin's ``rm_anova2`` data set (pingouin's test suite).

Lakens, D. (2013). Calculating and reporting effect sizes to facilitate cumulative science:
a practical primer for t-tests and ANOVAs. Frontiers in Psychology, 4, 863.
"""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rich.console import Console
from scipy import stats
from statsmodels.stats.anova import AnovaRM
from statsmodels.stats.multitest import multipletests

from study.errors import DataError
from study.stats.posthoc import (
    COMPARISON_COLUMNS,
    SIMPLE_EFFECT_COLUMNS,
    PosthocResult,
    pairwise,
    posthoc_table,
    simple_effects_table,
)

RTOL = 1e-10

# Factor names avoid "C": statsmodels (patsy) rejects a factor of that name.
DESIGNS = {
    "one factor, 4 levels": {"A": ["a1", "a2", "a3", "a4"]},
    "3 x 2": {"A": ["lo", "mid", "hi"], "B": [1, 2]},
    "2 x 3 x 4": {"A": ["x", "y"], "B": [10, 20, 30], "D": ["p", "q", "r", "s"]},
}

# (design, factor, by) triples exercised against the references.
CASES = [
    ("one factor, 4 levels", "A", None),
    ("3 x 2", "A", None),
    ("3 x 2", "B", None),
    ("3 x 2", "A", "B"),
    ("3 x 2", "B", "A"),
    ("2 x 3 x 4", "D", None),
    ("2 x 3 x 4", "B", "A"),
    ("2 x 3 x 4", "D", ("A", "B")),
    ("2 x 3 x 4", "A", ("D",)),
]


def case_id(case: tuple) -> str:
    design, factor, by = case
    return f"{design}: {factor} by {by}"


def long_table(
    levels: dict[str, list],
    n_subjects: int,
    seed: int,
    max_replicates: int = 1,
) -> pd.DataFrame:
    """Random long-format data with per-cell effects, rows shuffled.

    With ``max_replicates > 1`` every subject x cell has 1 .. max_replicates rows.
    """
    rng = np.random.default_rng(seed)
    cells = list(itertools.product(*levels.values()))
    cell_effect = rng.normal(scale=0.8, size=len(cells))
    rows = []
    for s in range(n_subjects):
        offset = rng.normal(scale=2.0)
        for c, cell in enumerate(cells):
            for _ in range(rng.integers(1, max_replicates + 1)):
                value = 10.0 + offset + cell_effect[c] + rng.normal()
                rows.append((f"P{s:02d}", *cell, value))
    frame = pd.DataFrame(rows, columns=["participant", *levels, "rt"])
    return frame.sample(frac=1.0, random_state=seed).reset_index(drop=True)


def as_tuple(by) -> tuple[str, ...]:
    if by is None:
        return ()
    return (by,) if isinstance(by, str) else tuple(by)


def reference_means(
    frame: pd.DataFrame, within: list[str], factor: str, by: tuple[str, ...]
) -> dict[tuple, pd.DataFrame]:
    """Per-subject means (subjects x levels of factor) for each by-level tuple.

    Two stages, written independently of the module: the mean of each subject x cell,
    then the unweighted mean of those cell means over the factors averaged out.
    """
    cells = frame.groupby(["participant", *within], sort=False)["rt"].mean().reset_index()
    keys = ["participant", *by, factor]
    marginal = cells.groupby(keys, sort=False)["rt"].mean().reset_index()
    out = {}
    groups = marginal.groupby(list(by), sort=False) if by else [((), marginal)]
    for key, part in groups:
        key = key if isinstance(key, tuple) else (key,)
        out[key] = part.pivot(index="participant", columns=factor, values="rt")
    return out


def family_rows(comparisons: pd.DataFrame, by: tuple[str, ...], key: tuple) -> pd.DataFrame:
    mask = np.ones(len(comparisons), dtype=bool)
    for name, value in zip(by, key):
        mask &= (comparisons[name] == value).to_numpy()
    return comparisons[mask]


def lakens_d_z(x: np.ndarray, y: np.ndarray) -> float:
    """Cohen's d_z, Lakens (2013) eq. 6: mean difference / SD of the differences."""
    diff = [xi - yi for xi, yi in zip(x, y)]
    m = sum(diff) / len(diff)
    sd = math.sqrt(sum((v - m) ** 2 for v in diff) / (len(diff) - 1))
    return m / sd


def lakens_g_av(x: np.ndarray, y: np.ndarray) -> float:
    """Hedges' g_av, Lakens (2013) eqs. 4 and 10.

    d_av = (M1 - M2) / ((SD1 + SD2) / 2), corrected by 1 - 3 / (4 (n1 + n2) - 9) with
    n1 = n2 = the number of pairs.
    """
    n = len(x)

    def sd(v):
        m = sum(v) / n
        return math.sqrt(sum((a - m) ** 2 for a in v) / (n - 1))

    d_av = (sum(x) / n - sum(y) / n) / ((sd(x) + sd(y)) / 2)
    return d_av * (1 - 3 / (4 * (n + n) - 9))


def assert_sig(actual: float, expected: float, digits: int) -> None:
    """``actual`` equals ``expected`` to ``digits`` significant digits."""
    assert float(f"{actual:.{digits}g}") == float(f"{expected:.{digits}g}"), (actual, expected)


# --------------------------------------------------------------------------------------
# Against scipy / statsmodels on the same per-subject means
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", CASES, ids=case_id)
@pytest.mark.parametrize("replicates", [False, True], ids=["single", "replicates"])
def test_t_and_p_match_ttest_rel(case: tuple, replicates: bool) -> None:
    """Every t, p, df, n and mean difference equals scipy's ttest_rel on the same means."""
    design, factor, by = case
    levels = DESIGNS[design]
    within = list(levels)
    frame = long_table(levels, n_subjects=7, seed=3, max_replicates=3 if replicates else 1)
    result = pairwise(frame, "rt", within, "participant", factor, by=by)
    by_t = as_tuple(by)
    references = reference_means(frame, within, factor, by_t)
    n_pairs = len(levels[factor]) * (len(levels[factor]) - 1) // 2
    assert len(result.comparisons) == n_pairs * len(references)
    for key, wide in references.items():
        rows = family_rows(result.comparisons, by_t, key)
        assert len(rows) == n_pairs
        for row in rows.itertuples(index=False):
            x = wide[row.a].to_numpy()
            y = wide[row.b].to_numpy()
            ref = stats.ttest_rel(x, y)
            assert row.t == pytest.approx(ref.statistic, rel=RTOL)
            assert row.p == pytest.approx(ref.pvalue, rel=1e-8)
            assert row.df == ref.df == len(x) - 1
            assert row.n == len(x)
            assert row.diff == pytest.approx(np.mean(x - y), rel=RTOL)
            assert row.mean_a == pytest.approx(np.mean(x), rel=RTOL)
            assert row.mean_b == pytest.approx(np.mean(y), rel=RTOL)
            assert row.se == pytest.approx(np.std(x - y, ddof=1) / math.sqrt(len(x)), rel=RTOL)


@pytest.mark.parametrize("method", ["holm", "bonferroni"])
@pytest.mark.parametrize("case", [CASES[0], CASES[3], CASES[7]], ids=case_id)
def test_adjustment_matches_multipletests(method: str, case: tuple) -> None:
    """p_adj equals statsmodels' multipletests within each family (each by level)."""
    design, factor, by = case
    levels = DESIGNS[design]
    frame = long_table(levels, n_subjects=6, seed=11)
    result = pairwise(frame, "rt", list(levels), "participant", factor, by=by, adjust=method)
    by_t = as_tuple(by)
    for key in itertools.product(*(levels[name] for name in by_t)):
        rows = family_rows(result.comparisons, by_t, key)
        expected = multipletests(rows["p"].to_numpy(), method=method)[1]
        np.testing.assert_allclose(rows["p_adj"].to_numpy(), expected, rtol=1e-12)
    assert result.adjust == method


def test_adjust_none_keeps_p() -> None:
    frame = long_table(DESIGNS["one factor, 4 levels"], n_subjects=6, seed=2)
    result = pairwise(frame, "rt", ["A"], "participant", "A", adjust="none")
    np.testing.assert_array_equal(result.comparisons["p_adj"], result.comparisons["p"])


def test_adjustment_is_per_by_level_not_global() -> None:
    """With by, Holm is applied per family, not over all rows together."""
    frame = long_table(DESIGNS["3 x 2"], n_subjects=8, seed=5)
    result = pairwise(frame, "rt", ["A", "B"], "participant", "A", by="B")
    global_holm = multipletests(result.comparisons["p"].to_numpy(), method="holm")[1]
    assert not np.allclose(result.comparisons["p_adj"].to_numpy(), global_holm)
    assert any("within each level of B" in note for note in result.notes)


@pytest.mark.parametrize("ci", [0.95, 0.9, 0.99])
def test_confidence_intervals_hand_computed(ci: float) -> None:
    """Both intervals equal diff -/+ t quantile * SD(d) / sqrt(n), computed by hand."""
    levels = DESIGNS["2 x 3 x 4"]
    frame = long_table(levels, n_subjects=9, seed=8, max_replicates=2)
    result = pairwise(frame, "rt", list(levels), "participant", "D", by="A", ci=ci)
    m = 6  # pairs of the 4 levels of D
    for key, wide in reference_means(frame, list(levels), "D", ("A",)).items():
        for row in family_rows(result.comparisons, ("A",), key).itertuples(index=False):
            d = wide[row.a].to_numpy() - wide[row.b].to_numpy()
            n = len(d)
            mean = sum(d) / n
            se = math.sqrt(sum((v - mean) ** 2 for v in d) / (n - 1)) / math.sqrt(n)
            q = stats.t.ppf(1 - (1 - ci) / 2, n - 1)
            q_bonf = stats.t.ppf(1 - (1 - ci) / (2 * m), n - 1)
            assert row.ci_low == pytest.approx(mean - q * se, rel=RTOL)
            assert row.ci_high == pytest.approx(mean + q * se, rel=RTOL)
            assert row.ci_bonf_low == pytest.approx(mean - q_bonf * se, rel=RTOL)
            assert row.ci_bonf_high == pytest.approx(mean + q_bonf * se, rel=RTOL)
            # scipy's own interval of the paired test agrees.
            interval = stats.ttest_rel(wide[row.a], wide[row.b]).confidence_interval(ci)
            assert (row.ci_low, row.ci_high) == pytest.approx(
                (interval.low, interval.high), rel=1e-9
            )


@pytest.mark.parametrize("case", CASES, ids=case_id)
def test_effect_sizes_match_lakens_formulas(case: tuple) -> None:
    """d_z and g_av equal the formulas of Lakens (2013), written independently here."""
    design, factor, by = case
    levels = DESIGNS[design]
    frame = long_table(levels, n_subjects=8, seed=13, max_replicates=2)
    result = pairwise(frame, "rt", list(levels), "participant", factor, by=by)
    by_t = as_tuple(by)
    for key, wide in reference_means(frame, list(levels), factor, by_t).items():
        for row in family_rows(result.comparisons, by_t, key).itertuples(index=False):
            x, y = list(wide[row.a]), list(wide[row.b])
            assert row.d_z == pytest.approx(lakens_d_z(x, y), rel=1e-9)
            assert row.g_av == pytest.approx(lakens_g_av(x, y), rel=1e-9)
            assert row.sd_diff == pytest.approx(np.std(np.subtract(x, y), ddof=1), rel=RTOL)


# --------------------------------------------------------------------------------------
# Published reference outputs
# --------------------------------------------------------------------------------------

# R's `sleep` data (Cushny & Peebles via Student 1908): extra hours of sleep of 10
# patients (ID 1..10) under two drugs.
SLEEP_GROUP_1 = [0.7, -1.6, -0.2, -1.2, -0.1, 3.4, 3.7, 0.8, 0.0, 2.0]
SLEEP_GROUP_2 = [1.9, 0.8, 1.1, 0.1, -0.1, 4.4, 5.5, 1.6, 4.6, 3.4]


def test_r_t_test_sleep_reference() -> None:
    """R, ``t.test(extra ~ group, data = sleep, paired = TRUE)`` (example of ?t.test):
    t = -4.0621, df = 9, p-value = 0.002833, 95 percent CI -2.4598858 -0.7001142,
    mean difference -1.58."""
    frame = pd.DataFrame(
        {
            "ID": list(range(1, 11)) * 2,
            "group": [1] * 10 + [2] * 10,
            "extra": SLEEP_GROUP_1 + SLEEP_GROUP_2,
        }
    )
    result = pairwise(frame, "extra", ["group"], "ID", "group", aggregate=None)
    (row,) = result.comparisons.itertuples(index=False)
    assert (row.a, row.b, row.n, row.df) == (1, 2, 10, 9)
    assert_sig(row.t, -4.0621, 5)
    assert_sig(row.p, 0.002833, 4)
    assert_sig(row.ci_low, -2.4598858, 8)
    assert_sig(row.ci_high, -0.7001142, 7)
    assert row.diff == pytest.approx(-1.58, abs=1e-12)
    # One comparison: every adjustment leaves p and the Bonferroni interval unchanged.
    assert row.p_adj == row.p
    assert (row.ci_bonf_low, row.ci_bonf_high) == pytest.approx((row.ci_low, row.ci_high))


# Lakens (2013), the movie ratings of 10 participants (Table 1 of the article).
MOVIE_1 = [9, 7, 8, 9, 8, 9, 9, 10, 9, 9]
MOVIE_2 = [9, 6, 7, 8, 7, 9, 8, 8, 8, 7]


def test_lakens_2013_reference() -> None:
    """Lakens (2013) reports for the within-subject comparison t(9) = 4.74, p = .001,
    Cohen's d_z = 1.50, Cohen's d_av = 1.13 and Hedges' g_av = 1.08."""
    frame = pd.DataFrame(
        {
            "participant": list(range(10)) * 2,
            "movie": ["movie 1"] * 10 + ["movie 2"] * 10,
            "rating": MOVIE_1 + MOVIE_2,
        }
    )
    result = pairwise(frame, "rating", ["movie"], "participant", "movie")
    (row,) = result.comparisons.itertuples(index=False)
    assert round(row.t, 2) == 4.74
    assert round(row.p, 3) == 0.001
    assert round(row.d_z, 2) == 1.50
    assert round(row.g_av, 2) == 1.08
    d_av = row.g_av / (1 - 3 / (8 * 10 - 9))
    assert round(d_av, 2) == 1.13
    assert row.diff == pytest.approx(1.0)


# pingouin's `rm_anova2` data set: Performance of 10 subjects at Time (Pre, Post) x
# Metric (Product, Client, Action); one list per cell, subjects 1..10.
RM_ANOVA2 = {
    ("Pre", "Product"): [13, 12, 17, 12, 19, 6, 17, 18, 23, 18],
    ("Pre", "Client"): [12, 19, 19, 25, 27, 12, 18, 29, 30, 12],
    ("Pre", "Action"): [17, 18, 24, 25, 19, 6, 30, 36, 24, 24],
    ("Post", "Product"): [18, 6, 21, 18, 18, 6, 24, 22, 18, 24],
    ("Post", "Client"): [30, 18, 31, 39, 28, 18, 36, 36, 38, 25],
    ("Post", "Action"): [34, 30, 32, 40, 27, 23, 38, 40, 32, 34],
}


def rm_anova2() -> pd.DataFrame:
    rows = [
        (subject, time, metric, value)
        for (time, metric), values in RM_ANOVA2.items()
        for subject, value in enumerate(values, start=1)
    ]
    return pd.DataFrame(rows, columns=["Subject", "Time", "Metric", "Performance"])


def test_jasp_marginal_means_reference() -> None:
    """JASP's t values of the post-hoc tests of the two main effects of rm_anova2, as
    pinned in pingouin's test suite (marginal means): Post - Pre 5.818; Action - Client
    1.559, Action - Product 7.714, Client - Product 5.110. Our pairs follow first
    appearance (Pre before Post; Product, Client, Action), so the signs flip."""
    data = rm_anova2()
    time = pairwise(data, "Performance", ["Time", "Metric"], "Subject", "Time")
    metric = pairwise(data, "Performance", ["Time", "Metric"], "Subject", "Metric")
    t_time = dict(zip(zip(time.comparisons.a, time.comparisons.b), time.comparisons.t))
    t_metric = dict(zip(zip(metric.comparisons.a, metric.comparisons.b), metric.comparisons.t))
    assert list(t_time) == [("Pre", "Post")]
    assert list(t_metric) == [("Product", "Client"), ("Product", "Action"), ("Client", "Action")]
    assert_sig(t_time["Pre", "Post"], -5.818, 4)
    assert_sig(t_metric["Client", "Action"], -1.559, 4)
    assert_sig(t_metric["Product", "Action"], -7.714, 4)
    assert_sig(t_metric["Product", "Client"], -5.110, 4)


# --------------------------------------------------------------------------------------
# Simple effects
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("factor", "by"), [("A", "B"), ("B", "A"), ("D", ("A", "B")), ("B", ("D",))]
)
def test_simple_effects_match_anovarm(factor: str, by) -> None:
    """The F test at each by level equals statsmodels' AnovaRM on that slice of the data
    (one row per subject x cell, so AnovaRM's mean over rows is the mean of cell means)."""
    levels = DESIGNS["2 x 3 x 4"]
    frame = long_table(levels, n_subjects=6, seed=21)
    result = pairwise(frame, "rt", list(levels), "participant", factor, by=by)
    by_t = as_tuple(by)
    effects = result.simple_effects
    assert list(effects.columns) == [*by_t, *SIMPLE_EFFECT_COLUMNS]
    keys = list(itertools.product(*(pd.unique(frame[name]) for name in by_t)))
    assert len(effects) == len(keys)
    for row, key in zip(effects.itertuples(index=False), keys):
        assert tuple(getattr(row, name) for name in by_t) == key
        mask = np.ones(len(frame), dtype=bool)
        for name, value in zip(by_t, key):
            mask &= (frame[name] == value).to_numpy()
        table = AnovaRM(
            frame[mask], "rt", "participant", within=[factor], aggregate_func="mean"
        ).fit().anova_table
        ref = table.loc[factor]
        assert row.F == pytest.approx(ref["F Value"], rel=1e-9)
        assert row.p == pytest.approx(ref["Pr > F"], rel=1e-7)
        assert (row.df1, row.df2) == (ref["Num DF"], ref["Den DF"])
        assert row.n == 6


def test_no_simple_effects_without_by() -> None:
    frame = long_table(DESIGNS["3 x 2"], n_subjects=5, seed=1)
    result = pairwise(frame, "rt", ["A", "B"], "participant", "A")
    assert result.simple_effects is None
    assert result.by == ()
    assert simple_effects_table(result) is None
    assert result.to_dict()["simple_effects"] is None


def test_simple_effects_two_level_factor_is_t_squared() -> None:
    """With 2 levels the simple-effect F equals the paired t squared at that level."""
    levels = DESIGNS["2 x 3 x 4"]
    frame = long_table(levels, n_subjects=7, seed=4, max_replicates=2)
    result = pairwise(frame, "rt", list(levels), "participant", "A", by="B")
    np.testing.assert_allclose(
        result.simple_effects["F"].to_numpy(), result.comparisons["t"].to_numpy() ** 2, rtol=1e-9
    )
    np.testing.assert_allclose(
        result.simple_effects["p"].to_numpy(), result.comparisons["p"].to_numpy(), rtol=1e-7
    )


# --------------------------------------------------------------------------------------
# Layout, order, serialisation, rendering
# --------------------------------------------------------------------------------------


def test_columns_order_and_levels() -> None:
    levels = DESIGNS["2 x 3 x 4"]
    frame = long_table(levels, n_subjects=5, seed=6)
    result = pairwise(frame, "rt", list(levels), "participant", "B", by=("D", "A"))
    assert isinstance(result, PosthocResult)
    comparisons = result.comparisons
    assert list(comparisons.columns) == ["D", "A", *COMPARISON_COLUMNS]
    # Levels in order of first appearance in the (shuffled) table.
    first = {name: tuple(pd.unique(frame[name])) for name in levels}
    assert result.levels == first
    pairs = list(itertools.combinations(first["B"], 2))
    expected = [
        (d, a, x, y) for d in first["D"] for a in first["A"] for x, y in pairs
    ]
    assert list(comparisons[["D", "A", "a", "b"]].itertuples(index=False, name=None)) == expected
    assert comparisons["n"].dtype == np.int64 and comparisons["df"].dtype == np.int64
    assert result.n_subjects == 5 and result.within == ("A", "B", "D")
    assert result.factor == "B" and result.by == ("D", "A") and result.ci == 0.95


def test_marginal_means_weight_cells_equally() -> None:
    """Replicates are averaged within a cell first: a cell with many rows does not
    outweigh the other cells of the marginal mean."""
    rows = []
    for s, offset in enumerate([0.0, 1.0, 3.0]):
        rows += [(s, "a1", "b1", 10.0 + offset)] * 5  # five replicates
        rows += [(s, "a1", "b2", 20.0 + offset)]
        rows += [(s, "a2", "b1", 12.0 + 2 * offset), (s, "a2", "b2", 16.0)]
    frame = pd.DataFrame(rows, columns=["s", "A", "B", "y"])
    result = pairwise(frame, "y", ["A", "B"], "s", "A")
    (row,) = result.comparisons.itertuples(index=False)
    a1 = np.array([15.0, 16.0, 18.0])
    a2 = np.array([14.0, 15.0, 17.0])
    assert row.mean_a == pytest.approx(a1.mean())
    assert row.mean_b == pytest.approx(a2.mean())


def test_to_dict_is_json_serialisable() -> None:
    levels = {"A": ["x", "y", "z"], "B": [1, 2]}
    frame = long_table(levels, n_subjects=4, seed=9)
    result = pairwise(frame, "rt", ["A", "B"], "participant", "A", by="B")
    payload = result.to_dict()
    text = json.dumps(payload, allow_nan=False)
    back = json.loads(text)
    assert back["factor"] == "A" and back["by"] == ["B"] and back["adjust"] == "holm"
    assert back["levels"]["B"] == [1, 2]
    assert len(back["comparisons"]) == 6 and len(back["simple_effects"]) == 2
    first = back["comparisons"][0]
    assert list(first) == ["B", *COMPARISON_COLUMNS]
    assert isinstance(first["n"], int) and isinstance(first["df"], int)
    assert first["t"] == pytest.approx(result.comparisons["t"].iloc[0])
    assert back["notes"] == list(result.notes)


def test_posthoc_table_renders() -> None:
    frame = long_table(DESIGNS["3 x 2"], n_subjects=6, seed=10)
    result = pairwise(frame, "rt", ["A", "B"], "participant", "A", by="B", ci=0.9)
    table = posthoc_table(result)
    headers = [column.header for column in table.columns]
    assert headers == ["B", "Comparison", "n", "Diff", "t", "df", "p adj", "90% CI", "d_z"]
    assert table.row_count == 6
    assert list(table.columns[1].cells)[:3] == ["lo - mid", "lo - hi", "mid - hi"]
    console = Console(width=200, record=True, color_system=None)
    console.print(table)
    console.print(simple_effects_table(result))
    text = console.export_text()
    assert "Pairwise comparisons of A on rt at each level of B" in text
    assert "Holm adjustment for 3 comparison(s) within each level of B" in text
    assert "Simple effects of A on rt at each level of B" in text


# --------------------------------------------------------------------------------------
# Zero variance and errors
# --------------------------------------------------------------------------------------


def test_zero_variance_difference_is_nan_with_note() -> None:
    """Level b = level a + 0.5 for every subject: that comparison has no t; the others are
    still tested and adjusted with it counted in the family (as p = 1)."""
    rng = np.random.default_rng(0)
    rows = []
    for s in range(6):
        base = rng.normal(10, 2)
        rows += [(s, "a", base), (s, "b", base + 0.5), (s, "c", base + rng.normal(1, 1))]
    frame = pd.DataFrame(rows, columns=["s", "L", "y"])
    result = pairwise(frame, "y", ["L"], "s", "L")
    rows = result.comparisons.set_index(["a", "b"])
    bad = rows.loc[("a", "b")]
    for column in ("t", "p", "p_adj", "ci_low", "ci_high", "ci_bonf_low", "ci_bonf_high", "d_z"):
        assert math.isnan(bad[column]), column
    assert bad["diff"] == pytest.approx(-0.5)
    assert math.isfinite(bad["g_av"])
    assert any("a - b" in note and "zero variance" in note for note in result.notes)
    p = result.comparisons["p"].to_numpy()
    expected = multipletests(np.where(np.isnan(p), 1.0, p), method="holm")[1]
    finite = ~np.isnan(p)
    np.testing.assert_allclose(result.comparisons["p_adj"].to_numpy()[finite], expected[finite])
    record = result.to_dict()["comparisons"][0]
    assert record["t"] is None and record["p_adj"] is None
    json.dumps(result.to_dict(), allow_nan=False)


def test_zero_variance_simple_effect_is_nan_with_note() -> None:
    rows = []
    for s, base in enumerate([1.0, 4.0, 2.5]):
        rows += [(s, "u", "a", base), (s, "u", "b", base + 1.0)]
        rows += [(s, "v", "a", base), (s, "v", "b", base * 2)]
    frame = pd.DataFrame(rows, columns=["s", "B", "L", "y"])
    result = pairwise(frame, "y", ["B", "L"], "s", "L", by="B")
    effects = result.simple_effects.set_index("B")
    assert math.isnan(effects.loc["u", "F"]) and math.isfinite(effects.loc["v", "F"])
    assert any("simple effect of L at B=u" in note for note in result.notes)
    assert math.isnan(result.comparisons.set_index("B").loc["u", "t"])


def error_frame() -> pd.DataFrame:
    return long_table(DESIGNS["3 x 2"], n_subjects=4, seed=0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"factor": "Z"}, "factor 'Z' is not one of the within-subject factors 'A', 'B'"),
        ({"factor": "A", "by": "Z"}, "by factor 'Z' is not one of the within-subject"),
        ({"factor": "A", "by": "A"}, "factor 'A' is also in by"),
        ({"factor": "A", "by": ("B", "B")}, "by lists factor.s. more than once: B"),
        ({"factor": "A", "adjust": "fdr"}, "adjust must be one of 'holm', 'bonferroni', 'none'"),
        ({"factor": "A", "ci": 1.0}, "ci must be a confidence level strictly between 0 and 1"),
        ({"factor": "A", "ci": 95}, "ci must be a confidence level"),
        ({"factor": "A", "aggregate": "median"}, "aggregate must be one of"),
    ],
)
def test_argument_errors_name_the_problem(kwargs: dict, match: str) -> None:
    with pytest.raises(DataError, match=match):
        pairwise(error_frame(), "rt", ["A", "B"], "participant", **kwargs)


def test_missing_column_is_named() -> None:
    with pytest.raises(DataError, match="missing column.s. 'Q'"):
        pairwise(error_frame(), "rt", ["A", "Q"], "participant", "A")


def test_by_factor_named_like_a_result_column() -> None:
    frame = error_frame().rename(columns={"B": "t"})
    with pytest.raises(DataError, match="by factor 't' has the name of a result column"):
        pairwise(frame, "rt", ["A", "t"], "participant", "A", by="t")


def test_fewer_than_two_levels() -> None:
    frame = error_frame()
    frame = frame[frame["A"] == "lo"]
    with pytest.raises(DataError, match=r"factor 'A' has 1 level\(s\) \('lo',\)"):
        pairwise(frame, "rt", ["A", "B"], "participant", "A")


def test_fewer_than_two_subjects() -> None:
    frame = error_frame()
    frame = frame[frame["participant"] == "P00"]
    with pytest.raises(DataError, match="need at least 2 subjects in column 'participant'"):
        pairwise(frame, "rt", ["A", "B"], "participant", "A")


def test_incomplete_subjects_are_named() -> None:
    frame = error_frame()
    drop = ((frame["participant"] == "P01") & (frame["A"] == "hi") & (frame["B"] == 2)) | (
        (frame["participant"] == "P03") & (frame["A"] == "lo")
    )
    frame = frame[~drop]
    with pytest.raises(DataError, match="incomplete participants") as info:
        pairwise(frame, "rt", ["A", "B"], "participant", "B")
    message = str(info.value)
    assert "P01 (missing A=hi, B=2)" in message
    assert "P03 (missing A=lo, B=1; A=lo, B=2)" in message
    assert "P00" not in message and "P02" not in message


def test_nan_cell_mean_is_named() -> None:
    frame = error_frame()
    frame.loc[(frame["participant"] == "P02") & (frame["A"] == "mid") & (frame["B"] == 1), "rt"] = (
        np.nan
    )
    with pytest.raises(DataError, match=r"P02 \(NaN at A=mid, B=1\)"):
        pairwise(frame, "rt", ["A", "B"], "participant", "A")


def test_replicates_need_aggregate() -> None:
    frame = long_table(DESIGNS["3 x 2"], n_subjects=4, seed=0, max_replicates=3)
    with pytest.raises(DataError, match="pass aggregate='mean'"):
        pairwise(frame, "rt", ["A", "B"], "participant", "A", aggregate=None)


def test_infinite_values_rejected() -> None:
    frame = error_frame()
    frame.loc[0, "rt"] = np.inf
    with pytest.raises(DataError, match="column 'rt' has 1 infinite value"):
        pairwise(frame, "rt", ["A", "B"], "participant", "A")


# --------------------------------------------------------------------------------------
# Property: any balanced random data set agrees with scipy
# --------------------------------------------------------------------------------------


@settings(max_examples=25, deadline=None)
@given(
    n_subjects=st.integers(2, 8),
    n_levels=st.integers(2, 4),
    n_other=st.integers(1, 3),
    seed=st.integers(0, 2**32 - 1),
)
def test_property_matches_ttest_rel(n_subjects: int, n_levels: int, n_other: int, seed: int):
    levels = {"A": [f"a{i}" for i in range(n_levels)], "B": list(range(n_other))}
    frame = long_table(levels, n_subjects=n_subjects, seed=seed % 1000, max_replicates=2)
    result = pairwise(frame, "rt", ["A", "B"], "participant", "A")
    wide = reference_means(frame, ["A", "B"], "A", ())[()]
    for row in result.comparisons.itertuples(index=False):
        ref = stats.ttest_rel(wide[row.a], wide[row.b])
        assert row.t == pytest.approx(ref.statistic, rel=1e-9)
        assert row.p == pytest.approx(ref.pvalue, rel=1e-7, abs=1e-300)
