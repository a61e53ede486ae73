"""Tests of the repeated-measures ANOVA (study.stats.anova)."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from statsmodels.stats.anova import AnovaRM

from study.errors import DataError
from study.stats import (
    AnovaResult,
    Effect,
    contrast_scores,
    effect_contrast,
    effect_terms,
    helmert_contrast,
    rm_anova,
    rm_anova_cells,
)

RTOL = 1e-9

# Factor names avoid "C": statsmodels (patsy) rejects a factor of that name.
DESIGNS = {
    "one factor, 4 levels": {"A": ["a1", "a2", "a3", "a4"]},
    "3 x 2": {"A": ["lo", "mid", "hi"], "B": [1, 2]},
    "2 x 3 x 4": {"A": ["x", "y"], "B": [10, 20, 30], "D": ["p", "q", "r", "s"]},
    "2 x 3 x 2 x 2": {"A": ["x", "y"], "B": [0.5, 1.5, 2.5], "D": ["p", "q"], "E": [7, 8]},
}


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


def reference_table(frame: pd.DataFrame, within: list[str], aggregate: bool) -> pd.DataFrame:
    """ANOVA table of statsmodels' AnovaRM, the independent reference implementation."""
    model = AnovaRM(
        frame, "rt", "participant", within=within, aggregate_func="mean" if aggregate else None
    )
    return model.fit().anova_table


@pytest.mark.parametrize("design", list(DESIGNS))
@pytest.mark.parametrize("replicates", [False, True], ids=["single", "replicates"])
def test_matches_statsmodels(design: str, replicates: bool) -> None:
    """F, df1, df2 and p equal those of statsmodels' AnovaRM (independent reference)."""
    levels = DESIGNS[design]
    within = list(levels)
    frame = long_table(
        levels, n_subjects=5, seed=len(within), max_replicates=3 if replicates else 1
    )
    if replicates:
        # A NaN among replicates is ignored by both implementations' mean.
        duplicated = frame.duplicated(["participant", *within], keep=False)
        frame.loc[frame.index[duplicated][0], "rt"] = np.nan

    result = rm_anova(frame, "rt", within, "participant", aggregate="mean" if replicates else None)
    expected = reference_table(frame, within, replicates)

    ours = result.to_frame()
    assert sorted(ours.index) == sorted(expected.index)
    expected = expected.loc[ours.index]
    np.testing.assert_array_equal(ours["df1"], expected["Num DF"])
    np.testing.assert_array_equal(ours["df2"], expected["Den DF"])
    np.testing.assert_allclose(ours["F"], expected["F Value"], rtol=RTOL)
    np.testing.assert_allclose(ours["p"], expected["Pr > F"], rtol=RTOL)
    assert result.replicates == ((1, 3) if replicates else (1, 1))


def test_statsmodels_order_up_to_three_factors() -> None:
    """Up to three factors the effects come in the order AnovaRM lists them."""
    levels = DESIGNS["2 x 3 x 4"]
    frame = long_table(levels, n_subjects=4, seed=1)
    result = rm_anova(frame, "rt", list(levels), "participant")
    expected = reference_table(frame, list(levels), aggregate=False)
    assert [e.effect for e in result.effects] == list(expected.index)


def test_effect_order_and_names() -> None:
    """Main effects, then interactions by order, combinations order, names in given order."""
    levels = {"E": [1, 2], "A": ["x", "y"], "D": ["p", "q"], "B": ["u", "v"]}
    frame = long_table(levels, n_subjects=3, seed=2)
    result = rm_anova(frame, "rt", ["E", "A", "D", "B"], "participant")
    assert [e.effect for e in result.effects] == [
        "E", "A", "D", "B",
        "E:A", "E:D", "E:B", "A:D", "A:B", "D:B",
        "E:A:D", "E:A:B", "E:D:B", "A:D:B",
        "E:A:D:B",
    ]  # fmt: skip
    assert effect_terms(3) == ((0,), (1,), (2,), (0, 1), (0, 2), (1, 2), (0, 1, 2))


def test_sums_of_squares_by_hand() -> None:
    """SS of a 2 x 3 design equal the univariate decomposition worked out by hand.

    Data (subject: a1 b1..b3 | a2 b1..b3), n = 3, grand mean G = 6:

        S1: 2 4 3 | 6 7 8     subject mean 5
        S2: 4 5 6 | 7 6 8     subject mean 6
        S3: 3 6 6 | 9 8 10    subject mean 7

    A means 13/3, 23/3        SS_A   = n*b*sum (A - G)^2 = 9 * 2 * (5/3)^2 = 50
    A x S means a1: 3 5 5, a2: 7 7 9; residuals A.S - A - S + G = -1/3 2/3 -1/3 | 1/3 -2/3 1/3
                              SS_AxS = b * 12/9 = 4
    B means 31/6, 6, 41/6     SS_B   = n*a*sum (B - G)^2 = 6 * 50/36 = 25/3
    B x S residuals b1: -1/6 2/6 -1/6, b2: 1/2 -1/2 0, b3: -2/6 1/6 1/6
                              SS_BxS = a * 30/36 = 5/3
    A x B cell means 3 5 5 | 22/3 7 26/3; residuals -1/2 2/3 -1/6 | 1/2 -2/3 1/6
                              SS_AB  = n * 52/36 = 13/3
    Within-subject total sum (y - S)^2 = 28 + 10 + 32 = 70, so
                              SS_ABxS = 70 - 50 - 4 - 25/3 - 5/3 - 13/3 = 5/3
    F_A = 50/1 / (4/2) = 25,  F_B = (25/3)/2 / ((5/3)/4) = 10,  F_AB = (13/3)/2 / ((5/3)/4) = 5.2
    """
    data = {"S1": [2, 4, 3, 6, 7, 8], "S2": [4, 5, 6, 7, 6, 8], "S3": [3, 6, 6, 9, 8, 10]}
    rows = [
        (s, a, b, values[3 * i + j])
        for s, values in data.items()
        for i, a in enumerate(["a1", "a2"])
        for j, b in enumerate(["b1", "b2", "b3"])
    ]
    frame = pd.DataFrame(rows, columns=["subject", "A", "B", "y"])
    result = rm_anova(frame, "y", ["A", "B"], "subject")
    expected = {
        "A": (1, 2, 50.0, 4.0, 25.0),
        "B": (2, 4, 25 / 3, 5 / 3, 10.0),
        "A:B": (2, 4, 13 / 3, 5 / 3, 5.2),
    }
    assert [e.effect for e in result.effects] == list(expected)
    for effect in result.effects:
        df1, df2, ss, ss_error, f_value = expected[effect.effect]
        assert (effect.df1, effect.df2) == (df1, df2)
        assert effect.ss == pytest.approx(ss, rel=1e-12)
        assert effect.ss_error == pytest.approx(ss_error, rel=1e-12)
        assert effect.F == pytest.approx(f_value, rel=1e-12)


def test_result_fields() -> None:
    """Levels in order of first appearance, plain labels, counts of subjects and replicates."""
    frame = pd.DataFrame(
        {
            "subject": ["s2", "s2", "s1", "s1", "s2", "s1", "s1"],
            "hand": ["right", "left", "left", "right", "left", "right", "right"],
            "gain": [2, 1, 1, 2, 1, 2, 2],
            "force": [1.0, 2.0, 3.0, 5.0, 4.0, 6.0, 7.0],
        }
    )
    result = rm_anova(frame, "force", ["hand"], "subject", aggregate="mean")
    assert isinstance(result, AnovaResult)
    assert result.levels == {"hand": ("right", "left")}
    assert result.within == ("hand",)
    assert (result.dv, result.subject, result.n_subjects) == ("force", "subject", 2)
    assert result.replicates == (1, 3)
    numeric = rm_anova(frame, "force", ["gain"], "subject", aggregate="mean")
    assert numeric.levels == {"gain": (2, 1)}
    assert type(numeric.levels["gain"][0]) is int


def test_to_dict_and_frame() -> None:
    """to_dict is plain JSON data; to_frame has one row per effect."""
    frame = long_table(DESIGNS["3 x 2"], n_subjects=4, seed=3)
    result = rm_anova(frame, "rt", ["A", "B"], "participant")
    data = result.to_dict()
    assert list(data) == ["dv", "effects", "n_subjects", "ss_subjects", "dropped", "warnings"]
    assert data["dv"] == "rt"
    assert (data["n_subjects"], data["dropped"], data["warnings"]) == (4, [], [])
    assert data["ss_subjects"] == result.ss_subjects
    assert [e["effect"] for e in data["effects"]] == ["A", "B", "A:B"]
    statistics = ("F", "p", "ss", "ss_error", "W", "p_W", "eps_gg", "p_gg", "eps_hf", "p_hf",
                  "pes", "ges")  # fmt: skip
    for row, effect in zip(data["effects"], result.effects):
        assert list(row) == list(Effect._fields) == ["effect", "df1", "df2", *statistics]
        assert type(row["df1"]) is int and type(row["df2"]) is int
        for key in statistics:
            if key in ("W", "p_W") and effect.df1 == 1:
                assert row[key] is None  # nothing to test with one degree of freedom
                continue
            assert type(row[key]) is float
            assert row[key] == getattr(effect, key)
    json.dumps(data, allow_nan=False)

    table = result.to_frame()
    assert list(table.index) == ["A", "B", "A:B"]
    assert list(table.columns) == ["df1", "df2", *statistics]
    assert table.loc["A:B", "df1"] == 2
    assert np.isnan(table.loc["B", "W"]) and table.loc["B", "eps_gg"] == 1.0


def test_zero_error_variance_gives_nan_f() -> None:
    """An effect without error variance has F = p = NaN, exported as None."""
    rows = [
        (s, a, offset + effect)
        for s, offset in [("s1", 0.1), ("s2", 3.7), ("s3", -1.3)]
        for a, effect in [("x", 0.0), ("y", 0.3), ("z", 0.7)]
    ]
    frame = pd.DataFrame(rows, columns=["subject", "A", "y"])
    result = rm_anova(frame, "y", ["A"], "subject")
    (effect,) = result.effects
    assert np.isnan(effect.F) and np.isnan(effect.p)
    # Cell means 0.0, 0.3, 0.7 about their mean 1/3, times n = 3.
    assert effect.ss == pytest.approx(3 * ((1 / 3) ** 2 + (1 / 30) ** 2 + (11 / 30) ** 2))
    row = result.to_dict()["effects"][0]
    assert row["F"] is None and row["p"] is None
    json.dumps(result.to_dict(), allow_nan=False)


def test_non_interference_batch_matches_one_by_one() -> None:
    """Non-interference: a batch of data sets gives the same answer as analysing each alone."""
    rng = np.random.default_rng(4)
    levels, names = (3, 2, 4), ("A", "B", "D")
    y = rng.normal(size=(5, 4, 6, 24)) + rng.normal(size=24)
    batch = rm_anova_cells(y, levels, names)
    assert batch.F.shape == batch.p.shape == batch.ss.shape == (5, 4, 7)
    assert batch.effects == ("A", "B", "D", "A:B", "A:D", "B:D", "A:B:D")
    for index in np.ndindex(5, 4):
        single = rm_anova_cells(y[index], levels, names)
        np.testing.assert_array_equal(single.df1, batch.df1)
        np.testing.assert_array_equal(single.df2, batch.df2)
        for field in ("F", "p", "ss", "ss_error"):
            np.testing.assert_allclose(
                getattr(batch, field)[index], getattr(single, field), rtol=1e-12
            )


def test_cells_core_matches_table_api() -> None:
    """rm_anova on a table equals rm_anova_cells on its cell-mean matrix."""
    levels = DESIGNS["3 x 2"]
    frame = long_table(levels, n_subjects=4, seed=5)
    result = rm_anova(frame, "rt", list(levels), "participant")
    cells = frame.pivot_table(index="participant", columns=["A", "B"], values="rt", sort=False)
    ordered = cells.loc[:, list(itertools.product(*result.levels.values()))]
    arrays = rm_anova_cells(ordered.to_numpy(), [3, 2], ["A", "B"])
    np.testing.assert_allclose(arrays.F, [e.F for e in result.effects], rtol=1e-12)


def test_contrasts_are_an_orthonormal_basis() -> None:
    """All effect contrasts together form an orthonormal basis orthogonal to the ones."""
    np.testing.assert_allclose(helmert_contrast(4) @ helmert_contrast(4).T, np.eye(3), atol=1e-15)
    levels = (2, 3, 4)
    stacked = np.vstack([effect_contrast(levels, term) for term in effect_terms(3)])
    assert stacked.shape == (23, 24)
    np.testing.assert_allclose(stacked @ stacked.T, np.eye(23), atol=1e-14)
    np.testing.assert_allclose(stacked.sum(axis=1), 0.0, atol=1e-14)
    y = np.random.default_rng(6).normal(size=(2, 5, 24))
    scores = contrast_scores(y, levels, [(1,), (0, 2)])
    assert [z.shape for z in scores] == [(2, 5, 2), (2, 5, 3)]
    np.testing.assert_allclose(scores[1], y @ effect_contrast(levels, (0, 2)).T, atol=1e-12)


def complete_2x2() -> pd.DataFrame:
    return pd.DataFrame(
        {
            "subject": ["s1"] * 4 + ["s2"] * 4 + ["s3"] * 4,
            "A": ["x", "x", "y", "y"] * 3,
            "B": ["u", "v", "u", "v"] * 3,
            "y": np.arange(12.0) ** 1.5,
        }
    )


def test_error_missing_columns() -> None:
    message = r"missing column\(s\) 'time', 'Bee'; available columns: 'subject', 'A', 'B', 'y'"
    with pytest.raises(DataError, match=message):
        rm_anova(complete_2x2(), "time", ["A", "Bee"], "subject")


def test_error_single_level() -> None:
    frame = complete_2x2().assign(B="u")
    with pytest.raises(DataError, match=r"factor 'B' has 1 level.*at least 2"):
        rm_anova(frame, "y", ["A", "B"], "subject", aggregate="mean")


def test_error_non_numeric_dv() -> None:
    frame = complete_2x2().assign(y=lambda f: f["y"].map(str))
    with pytest.raises(DataError, match=r"dependent variable 'y' must be numeric"):
        rm_anova(frame, "y", ["A", "B"], "subject")


def test_error_one_subject() -> None:
    frame = complete_2x2().query("subject == 's2'")
    with pytest.raises(DataError, match=r"at least 2 subjects in column 'subject', got 1"):
        rm_anova(frame, "y", ["A", "B"], "subject")


@pytest.mark.parametrize(
    ("within", "dv", "subject", "message"),
    [
        (["A", "subject"], "y", "subject", r"factor 'subject' is also the subject column"),
        (["A", "y"], "y", "subject", r"factor 'y' is also the dependent variable"),
        (["A"], "subject", "subject", r"dv and subject are both 'subject'"),
        (["A", "A"], "y", "subject", r"more than once: A"),
        ("A", "y", "subject", r"sequence of column names, e\.g\. \['A'\]"),
        ([], "y", "subject", r"at least one factor"),
    ],
)
def test_error_bad_roles(within, dv: str, subject: str, message: str) -> None:
    with pytest.raises(DataError, match=message):
        rm_anova(complete_2x2(), dv, within, subject)


def test_error_replicates_without_aggregate() -> None:
    frame = complete_2x2()
    frame = pd.concat([frame, frame.iloc[[6]]], ignore_index=True)
    message = r"subject s2 has 2 rows in cell A=y, B=u.*aggregate='mean'"
    with pytest.raises(DataError, match=message):
        rm_anova(frame, "y", ["A", "B"], "subject")
    assert rm_anova(frame, "y", ["A", "B"], "subject", aggregate="mean").replicates == (1, 2)


def test_error_unknown_aggregate() -> None:
    with pytest.raises(DataError, match=r"aggregate must be one of None, 'mean', got 'median'"):
        rm_anova(complete_2x2(), "y", ["A", "B"], "subject", aggregate="median")


def test_error_incomplete_participants() -> None:
    """Every incomplete subject is named with its missing or NaN cells."""
    frame = complete_2x2()
    frame = frame.drop(index=[1, 10, 11])  # s1 lacks x/v; s3 lacks y/u and y/v
    frame.loc[4, "y"] = np.nan  # s2 x/u is NaN
    with pytest.raises(DataError) as caught:
        rm_anova(frame, "y", ["A", "B"], "subject")
    assert str(caught.value).startswith(
        "incomplete participants: s1 (missing A=x, B=v), s2 (NaN at A=x, B=u), "
        "s3 (missing A=y, B=u; A=y, B=v)"
    )


def test_drop_incomplete_participants() -> None:
    """drop_incomplete=True analyses the complete subjects and reports whom it dropped."""
    levels = DESIGNS["3 x 2"]
    frame = long_table(levels, n_subjects=6, seed=8, max_replicates=2)
    # Subjects and levels in a known order of first appearance (they name the cells).
    frame = frame.sort_values(["participant", "B", "A"], kind="stable", ignore_index=True)
    complete = rm_anova(frame, "rt", ["A", "B"], "participant", aggregate="mean")
    lacking = (frame["participant"] == "P01") & (frame["A"] == "mid") & (frame["B"] == 2)
    nan_cell = (frame["participant"] == "P04") & (frame["A"] == "lo")
    incomplete = frame[~lacking].copy()
    incomplete.loc[nan_cell, "rt"] = np.nan

    with pytest.raises(DataError) as caught:
        rm_anova(incomplete, "rt", ["A", "B"], "participant", aggregate="mean")
    assert str(caught.value) == (
        "incomplete participants: P01 (missing A=mid, B=2), P04 (NaN at A=lo, B=1; A=lo, B=2)"
        "; every subject needs a non-NaN value in every cell (or pass drop_incomplete=True to "
        "leave them out)"
    )

    result = rm_anova(
        incomplete, "rt", ["A", "B"], "participant", aggregate="mean", drop_incomplete=True
    )
    assert result.dropped == ("P01", "P04")
    assert result.warnings == (
        "dropped 2 incomplete participants: P01 (missing A=mid, B=2), "
        "P04 (NaN at A=lo, B=1; A=lo, B=2)",
    )
    assert result.n_subjects == 4
    kept = frame[~frame["participant"].isin(["P01", "P04"])]
    reference = rm_anova(kept, "rt", ["A", "B"], "participant", aggregate="mean")
    assert result.to_dict()["effects"] == reference.to_dict()["effects"]  # NaN-safe
    assert result.replicates == reference.replicates
    assert result.ss_subjects == reference.ss_subjects
    assert result.to_dict()["dropped"] == ["P01", "P04"]
    assert result.to_dict()["warnings"] == list(result.warnings)
    # Nothing to drop: the same as the default.
    again = rm_anova(frame, "rt", ["A", "B"], "participant", aggregate="mean", drop_incomplete=True)
    assert again.to_dict() == complete.to_dict() and again.dropped == () == again.warnings


def test_drop_incomplete_needs_two_complete_subjects() -> None:
    frame = complete_2x2().drop(index=[1, 10])  # s1 and s3 incomplete, only s2 complete
    with pytest.raises(DataError, match=r"only 1 of 3 subjects .*; at least 2 are needed "
                                        r"\(dropped 2 incomplete participants: s1 \(missing"):
        rm_anova(frame, "y", ["A", "B"], "subject", drop_incomplete=True)
    one = rm_anova(complete_2x2().drop(index=[1]), "y", ["A", "B"], "subject",
                   drop_incomplete=True)
    assert one.dropped == ("s1",) and one.warnings[0].startswith("dropped 1 incomplete participant:")
    with pytest.raises(DataError, match=r"drop_incomplete must be True or False, got 'yes'"):
        rm_anova(complete_2x2(), "y", ["A", "B"], "subject", drop_incomplete="yes")


def test_error_incomplete_lists_a_handful_of_cells() -> None:
    levels = {"A": list("pqrstu")}
    frame = long_table(levels, n_subjects=3, seed=7)
    frame = frame[~((frame["participant"] == "P01") & (frame["A"] != "p"))]
    with pytest.raises(DataError, match=r"P01 \(missing A=\w; A=\w; A=\w; and 2 more\)"):
        rm_anova(frame, "rt", ["A"], "participant")


def test_error_missing_factor_value_and_infinite_dv() -> None:
    frame = complete_2x2()
    frame.loc[3, "B"] = None
    with pytest.raises(DataError, match=r"column 'B' has missing values \(first at row 3\)"):
        rm_anova(frame, "y", ["A", "B"], "subject")
    frame = complete_2x2()
    frame.loc[5, "y"] = np.inf
    with pytest.raises(DataError, match=r"'y' has 1 infinite value.*subject s2 in cell A=x, B=v"):
        rm_anova(frame, "y", ["A", "B"], "subject")


@pytest.mark.parametrize(
    ("y", "levels", "names", "message"),
    [
        (np.zeros((4, 6)), (2, 3), ("A",), r"one name per factor"),
        (np.zeros((4, 5)), (2, 3), ("A", "B"), r"shape \(\.\.\., n_subjects, 6\)"),
        (np.zeros((1, 6)), (2, 3), ("A", "B"), r"at least 2 subjects, got 1"),
        (np.zeros((4, 3)), (1, 3), ("A", "B"), r"factor 'A' has 1 level"),
        (np.zeros((4, 4)), (2, 2), ("A", "A"), r"unique"),
    ],
)
def test_cells_errors(y, levels, names, message: str) -> None:
    with pytest.raises(DataError, match=message):
        rm_anova_cells(y, levels, names)


@settings(max_examples=100, deadline=None)
@given(
    n_subjects=st.integers(2, 4),
    values=st.lists(st.integers(-20, 20), min_size=4 * 6, max_size=4 * 6),
    permutation_seed=st.integers(0, 2**32 - 1),
)
def test_relabelling_and_permuting_rows_keeps_f(
    n_subjects: int, values: list[int], permutation_seed: int
) -> None:
    """Shuffling rows and renaming subjects and levels leaves every F unchanged."""
    rng = np.random.default_rng(permutation_seed)
    rows = [
        (f"s{s}", a, b, float(values[6 * s + 2 * i + j]))
        for s in range(n_subjects)
        for i, a in enumerate(["x", "y", "z"])
        for j, b in enumerate([1, 2])
    ]
    frame = pd.DataFrame(rows, columns=["subject", "A", "B", "y"])
    original = rm_anova(frame, "y", ["A", "B"], "subject")

    subjects = {f"s{s}": f"id{k}" for s, k in enumerate(rng.permutation(n_subjects))}
    a_labels = dict(zip(["x", "y", "z"], rng.permutation([10, 20, 30]).tolist()))
    shuffled = frame.iloc[rng.permutation(len(frame))].assign(
        subject=lambda f: f["subject"].map(subjects),
        A=lambda f: f["A"].map(a_labels),
        B=lambda f: f["B"].map({1: "second", 2: "first"}),
    )
    relabelled = rm_anova(shuffled, "y", ["A", "B"], "subject")

    # atol: an effect whose SS is rounding noise (F ~ 1e-33) is zero either way.
    np.testing.assert_allclose(
        [e.F for e in relabelled.effects], [e.F for e in original.effects], rtol=RTOL, atol=1e-12
    )
