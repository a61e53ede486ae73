"""Sphericity statistics and effect sizes of the repeated-measures ANOVA.

Reference values are published outputs of other software on public data sets (see
``tests/stats/data/README.md``); each is compared at the precision it was printed with,
which is four significant digits or better unless noted. The properties below them hold
for any data.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from study.stats import contrast_scores, effect_contrast, rm_anova, rm_anova_cells

DATA = Path(__file__).parent / "data"


def read(name: str) -> pd.DataFrame:
    return pd.read_csv(DATA / name, comment="#")


def assert_printed(actual: float, printed: str) -> None:
    """``actual`` rounds to ``printed``: within half a unit of its last printed digit."""
    mantissa, _, exponent = printed.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    half_unit = 0.5 * 10.0 ** (int(exponent or 0) - decimals)
    assert abs(actual - float(printed)) <= half_unit * (1 + 1e-9), (actual, printed)


def check(effect, expected: dict[str, str]) -> None:
    for field, printed in expected.items():
        assert_printed(getattr(effect, field), printed)


# --- Published references -----------------------------------------------------------------


def reaction_times() -> pd.DataFrame:
    frame = read("maxwell_delaney_reaction_time.csv")
    assert frame.shape == (60, 4)
    return frame


def test_r_one_way_six_conditions() -> None:
    """Six conditions of Maxwell & Delaney's Table 12.1 as one 6-level factor.

    Reference: R's ``?anova.mlm`` and ``?mauchly.test`` examples on ``reacttime``,
    ``anova(mlmfit, mlmfit0, X = ~1, test = "Spherical")`` and
    ``mauchly.test(mlmfit, X = ~1)``, printed in R's ``tests/Examples/stats-Ex.Rout.save``:
    Greenhouse-Geisser epsilon 0.4855, Huynh-Feldt epsilon 0.6778, F = 38.028 on (5, 45),
    Pr(>F) 4.4711e-15, G-G Pr 2.532e-08, H-F Pr 7.393e-11; W = 0.0311 (printed to four
    decimals), p-value = 0.04765. With d = 5 the second-order term of the Mauchly p-value
    matters: the first-order chi-square alone would give 0.0382.
    """
    frame = reaction_times().assign(cond=lambda f: f["angle"].astype(str) + f["noise"])
    result = rm_anova(frame, "rt", ["cond"], "subject")
    (effect,) = result.effects
    assert (effect.df1, effect.df2) == (5, 45)
    check(
        effect,
        {
            "eps_gg": "0.4855",
            "eps_hf": "0.6778",
            "F": "38.028",
            "p": "4.4711e-15",
            "p_gg": "2.532e-08",
            "p_hf": "7.393e-11",
            "W": "0.0311",
            "p_W": "0.04765",
        },
    )


def test_r_two_way_angle_by_noise() -> None:
    """Maxwell & Delaney's 3 (angle) x 2 (noise) reaction-time design.

    Reference: the same R outputs (``tests/Examples/stats-Ex.Rout.save``) with
    ``idata = data.frame(deg = gl(3, 1, 6), noise = gl(2, 3, 6))``:

    * angle (``M = ~deg + noise, X = ~noise``): GG 0.9616, HF 1.2176, F = 40.719 on
      (2, 18), Pr(>F) 2.0868e-07, G-G Pr 3.4017e-07, H-F Pr 2.0868e-07 (HF > 1 is used as
      1); Mauchly W = 0.9601, p-value = 0.8497.
    * angle:noise (``X = ~deg + noise``): GG 0.904 (R drops the trailing zero of 0.9040),
      HF 1.118, F = 45.31, Pr(>F) 9.4241e-08, G-G Pr 3.4539e-07, H-F Pr 9.4241e-08;
      W = 0.8938, p-value = 0.6381.
    * noise (``M = ~deg + noise, X = ~deg``): epsilons 1, F = 33.766 on (1, 9),
      Pr(>F) 0.00025597.
    """
    result = rm_anova(reaction_times(), "rt", ["angle", "noise"], "subject")
    angle, noise, interaction = result.effects
    assert [e.effect for e in result.effects] == ["angle", "noise", "angle:noise"]
    check(
        angle,
        {
            "eps_gg": "0.9616",
            "eps_hf": "1.2176",
            "F": "40.719",
            "p": "2.0868e-07",
            "p_gg": "3.4017e-07",
            "p_hf": "2.0868e-07",
            "W": "0.9601",
            "p_W": "0.8497",
        },
    )
    check(
        interaction,
        {
            "eps_gg": "0.9040",
            "eps_hf": "1.118",
            "F": "45.31",
            "p": "9.4241e-08",
            "p_gg": "3.4539e-07",
            "p_hf": "9.4241e-08",
            "W": "0.8938",
            "p_W": "0.6381",
        },
    )
    check(noise, {"F": "33.766", "p": "0.00025597", "p_gg": "0.00025597", "p_hf": "0.00025597"})
    assert noise.eps_gg == noise.eps_hf == 1.0
    assert math.isnan(noise.W) and math.isnan(noise.p_W)
    # Generalized eta squared of Olejnik & Algina (2003) for this design: .39 for both
    # main effects (SS 289,920 and 285,660 against SS_subjects 292,140 + all errors 161,100).
    assert round(angle.ges, 2) == round(noise.ges, 2) == 0.39
    assert result.ss_subjects == pytest.approx(292140.0, rel=1e-12)


def test_jamovi_one_way_with_missing_values() -> None:
    """pingouin's ``rm_anova_wide``: four time points, three subjects with a missing value.

    Reference: pingouin ``tests/test_parametric.py::test_rm_anova``, values compared with
    JAMOVI after listwise deletion (9 subjects): F = 5.20065, p-unc = 0.00656,
    ng2 = 0.34639, np2 = 0.39397, eps = 0.69433, W-spher = 0.30678, p-GG-corr = 0.01670.
    """
    wide = read("pingouin_rm_anova_wide.csv")
    wide.insert(0, "subject", [f"s{i}" for i in range(1, len(wide) + 1)])
    frame = wide.melt(id_vars="subject", var_name="time", value_name="score")
    result = rm_anova(frame, "score", ["time"], "subject", drop_incomplete=True)
    assert result.dropped == ("s3", "s7", "s11")
    assert result.n_subjects == 9
    (effect,) = result.effects
    assert (effect.df1, effect.df2) == (3, 24)
    check(
        effect,
        {
            "F": "5.20065",
            "p": "0.00656",
            "ges": "0.34639",
            "pes": "0.39397",
            "eps_gg": "0.69433",
            "W": "0.30678",
            "p_gg": "0.01670",
        },
    )


def test_jamovi_two_way_time_by_metric() -> None:
    """pingouin's ``rm_anova2``: Time (2) x Metric (3), 10 subjects.

    Reference: pingouin ``tests/test_parametric.py::test_rm_anova2``, compared with JAMOVI:
    F = [33.85228, 26.95919, 12.63227], ng2 = [0.25401, 0.35933, 0.08442],
    np2 = [0.78998, 0.74972, 0.58395], eps = [1.0, 0.96910, 0.72717],
    W-spher = [NaN, 0.96812, 0.6248], p-spher = [1.0, 0.87844, 0.15239] (pingouin reports
    p = 1 for the two-level Time, which has nothing to test; here it is NaN).
    """
    result = rm_anova(read("pingouin_rm_anova2.csv"), "Performance", ["Time", "Metric"], "Subject")
    time, metric, interaction = result.effects
    assert [e.effect for e in result.effects] == ["Time", "Metric", "Time:Metric"]
    check(time, {"F": "33.85228", "ges": "0.25401", "pes": "0.78998", "eps_gg": "1.0"})
    check(
        metric,
        {
            "F": "26.95919",
            "ges": "0.35933",
            "pes": "0.74972",
            "eps_gg": "0.96910",
            "W": "0.96812",
            "p_W": "0.87844",
        },
    )
    check(
        interaction,
        {
            "F": "12.63227",
            "ges": "0.08442",
            "pes": "0.58395",
            "eps_gg": "0.72717",
            "W": "0.6248",
            "p_W": "0.15239",
        },
    )
    assert math.isnan(time.W) and time.p_gg == time.p_hf == time.p


def test_afex_non_spherical_three_by_three() -> None:
    """A heteroscedastic 3 x 3 design whose interaction has four degrees of freedom.

    Reference: pingouin ``tests/test_parametric.py::test_rm_anova2``, values from R
    ``afex::aov_ez``: F = [53.9024, 3.53315, 3.05294], eps = [0.76334, 0.86145, 0.67162],
    p-GG-corr = [0.0, 0.05118, 0.04513], W-spher = [0.68997, 0.83917, 0.32683],
    p-spher = [0.08962, 0.31991, 0.12972]. afex takes Mauchly's test from ``car``, whose
    second-order term uses the number of cells of the design (9), as this module does.
    """
    result = rm_anova(read("pingouin_nonspherical_3x3.csv"), "y", ["A", "B"], "S")
    expected = {
        "F": ["53.9024", "3.53315", "3.05294"],
        "eps_gg": ["0.76334", "0.86145", "0.67162"],
        "p_gg": ["0.00000", "0.05118", "0.04513"],
        "W": ["0.68997", "0.83917", "0.32683"],
        "p_W": ["0.08962", "0.31991", "0.12972"],
    }
    assert [e.df1 for e in result.effects] == [2, 2, 4]
    for index, effect in enumerate(result.effects):
        check(effect, {field: values[index] for field, values in expected.items()})


# --- Properties ---------------------------------------------------------------------------

LEVELS = (3, 2, 4)
NAMES = ("A", "B", "D")
NEW_FIELDS = ("W", "p_W", "eps_gg", "p_gg", "eps_hf", "p_hf", "pes", "ges")


def non_spherical(rng: np.random.Generator, shape: tuple[int, ...], cells: int) -> np.ndarray:
    """Normal data with a random cell covariance (far from spherical) and cell effects."""
    mixing = rng.normal(size=(cells, cells)) * rng.uniform(0.2, 2.0, size=cells)
    return rng.normal(size=(*shape, cells)) @ mixing.T + rng.normal(size=cells)


def test_non_interference_batch_equals_one_by_one() -> None:
    """Non-interference: every statistic of a batch equals that of the same data set analysed alone."""
    rng = np.random.default_rng(11)
    y = non_spherical(rng, (4, 3, 9), 24)
    batch = rm_anova_cells(y, LEVELS, NAMES)
    for field in (*NEW_FIELDS, "ss_subjects"):
        assert getattr(batch, field).shape == ((4, 3, 7) if field != "ss_subjects" else (4, 3))
    for index in np.ndindex(4, 3):
        single = rm_anova_cells(y[index], LEVELS, NAMES)
        for field in (*NEW_FIELDS, "ss_subjects"):
            np.testing.assert_allclose(
                getattr(batch, field)[index], getattr(single, field), rtol=1e-10, atol=1e-300
            )


def test_ranges_and_one_degree_of_freedom() -> None:
    """eps_gg in [1/df1, 1], eps_hf >= eps_gg, W in (0, 1], p's in [0, 1], ges <= pes;
    effects with df1 == 1 have epsilon 1, no Mauchly test and p_gg == p_hf == p."""
    rng = np.random.default_rng(12)
    arrays = rm_anova_cells(non_spherical(rng, (500, 8), 24), LEVELS, NAMES)
    multi = arrays.df1 > 1
    assert multi.tolist() == [True, False, True, True, True, True, True]
    eps_gg, eps_hf = arrays.eps_gg[:, multi], arrays.eps_hf[:, multi]
    assert np.all(eps_gg >= 1 / arrays.df1[multi] - 1e-12) and np.all(eps_gg <= 1 + 1e-12)
    assert np.all(eps_hf >= eps_gg - 1e-12)
    assert np.any(eps_hf > 1)  # reported uncapped, while p_hf uses min(eps_hf, 1):
    assert np.all(arrays.p_hf[:, multi][eps_hf >= 1] == arrays.p[:, multi][eps_hf >= 1])
    w = arrays.W[:, multi]
    assert np.all((w > 0) & (w <= 1))
    for field in ("p_W", "p_gg", "p_hf", "pes", "ges"):
        values = getattr(arrays, field)[:, multi]
        assert np.all((values >= 0) & (values <= 1)), field
    assert np.all(arrays.ges <= arrays.pes + 1e-15)
    # Partial eta squared is the F statistic rescaled.
    f_df1 = arrays.F * arrays.df1
    np.testing.assert_allclose(arrays.pes, f_df1 / (f_df1 + arrays.df2), rtol=1e-12)
    one = ~multi
    assert np.all(arrays.eps_gg[:, one] == 1) and np.all(arrays.eps_hf[:, one] == 1)
    assert np.all(np.isnan(arrays.W[:, one])) and np.all(np.isnan(arrays.p_W[:, one]))
    assert np.array_equal(arrays.p_gg[:, one], arrays.p[:, one])
    assert np.array_equal(arrays.p_hf[:, one], arrays.p[:, one])


def test_matches_covariance_formulas_in_another_basis() -> None:
    """The statistics come from the covariance of the effect's contrasts in any orthonormal
    basis: recompute them from the cell covariance with a QR-rotated basis and the
    eigenvalue formulas (Mauchly 1940; Greenhouse and Geisser 1959)."""
    rng = np.random.default_rng(13)
    levels, names = (3, 4), ("A", "B")
    y = non_spherical(rng, (9,), 12)
    arrays = rm_anova_cells(y, levels, names)
    n = y.shape[0]
    cov = np.cov(y, rowvar=False)
    for index, term in enumerate([(0,), (1,), (0, 1)]):
        contrast = effect_contrast(levels, term)
        d = contrast.shape[0]
        rotation, _ = np.linalg.qr(rng.normal(size=(d, d)))
        basis = rotation @ contrast
        eig = np.linalg.eigvalsh(basis @ cov @ basis.T)
        eps_gg = eig.sum() ** 2 / (d * (eig**2).sum())
        w_stat = eig.prod() / eig.mean() ** d
        eps_hf = (n * d * eps_gg - 2) / (d * (n - 1 - d * eps_gg))
        assert arrays.eps_gg[index] == pytest.approx(eps_gg, rel=1e-10)
        assert arrays.eps_hf[index] == pytest.approx(eps_hf, rel=1e-10)
        assert arrays.W[index] == pytest.approx(w_stat, rel=1e-9)
    total_error = arrays.ss_error.sum()
    subject_ss = 12 * ((y.mean(axis=1) - y.mean()) ** 2).sum()
    np.testing.assert_allclose(
        arrays.ges, arrays.ss / (arrays.ss + subject_ss + total_error), rtol=1e-12
    )


@settings(max_examples=40, deadline=None)
@given(
    y=hnp.arrays(
        np.float64,
        (7, 6),
        elements=st.floats(-100, 100, allow_nan=False, width=64).map(lambda v: round(v, 3)),
    ),
    seed=st.integers(0, 2**32 - 1),
)
def test_invariant_to_level_order(y: np.ndarray, seed: int) -> None:
    """Reordering the levels of a factor changes the contrast basis, not the statistics."""
    levels = (3, 2)
    original = rm_anova_cells(y, levels, ("A", "B"))
    order = np.random.default_rng(seed).permutation(3)
    cube = y.reshape(7, 3, 2)[:, order, :]
    shuffled = rm_anova_cells(cube.reshape(7, 6), levels, ("A", "B"))
    for field in ("F", *NEW_FIELDS):
        np.testing.assert_allclose(
            getattr(shuffled, field), getattr(original, field), rtol=1e-7, atol=1e-9,
            err_msg=field,
        )


def test_few_subjects_and_degenerate_data() -> None:
    """With n - 1 < df1 there is no Mauchly test, and no Huynh-Feldt epsilon where its
    denominator n - 1 - df1 * eps_gg is not positive; NaN data give NaN; no error variance
    gives NaN sphericity statistics for df1 > 1 while epsilon stays 1 for df1 == 1."""
    rng = np.random.default_rng(14)
    few = rm_anova_cells(non_spherical(rng, (3,), 5), (5,), ("A",))  # n = 3, df1 = 4
    assert math.isnan(few.W[0]) and math.isnan(few.p_W[0])
    assert 1 / 4 <= few.eps_gg[0] <= 2 / 4  # a rank-2 covariance of 4 contrasts
    assert few.eps_hf[0] >= few.eps_gg[0] and 0 <= few.p_hf[0] <= 1
    two = rm_anova_cells(non_spherical(rng, (2,), 3), (3,), ("A",))  # n = 2, df1 = 2
    assert two.eps_gg[0] == pytest.approx(0.5)  # rank 1: n - 1 - df1 * eps_gg = 0
    assert math.isnan(two.eps_hf[0]) and math.isnan(two.p_hf[0]) and np.isfinite(two.p_gg[0])

    y = non_spherical(rng, (2, 6), 6)
    y[1, 2, 3] = np.nan
    arrays = rm_anova_cells(y, (3, 2), ("A", "B"))
    assert np.all(np.isfinite(arrays.eps_gg[0])) and np.all(np.isfinite(arrays.p_gg[0]))
    for field in ("F", *NEW_FIELDS):
        assert np.all(np.isnan(getattr(arrays, field)[1])), field

    offsets = rng.normal(size=(5, 1))
    flat = offsets + np.array([0.0, 0.3, 0.7, 0.1, 0.5, 0.2])  # no subject x cell variance
    arrays = rm_anova_cells(flat, (3, 2), ("A", "B"))
    assert np.all(np.isnan(arrays.F)) and np.all(np.isnan(arrays.pes))
    assert np.all(np.isnan(arrays.eps_gg[[0, 2]])) and np.all(np.isnan(arrays.W))
    assert arrays.eps_gg[1] == arrays.eps_hf[1] == 1.0
    assert np.all(arrays.ges >= 0) and np.all(arrays.ges <= 1)


def test_scores_give_the_error_sums_of_squares() -> None:
    """The SSCP of the centred contrast scores has the effect's error SS as its trace."""
    rng = np.random.default_rng(15)
    y = non_spherical(rng, (6,), 24)
    arrays = rm_anova_cells(y, LEVELS, NAMES)
    for index, z in enumerate(contrast_scores(y, LEVELS)):
        centred = z - z.mean(axis=0)
        assert np.trace(centred.T @ centred) == pytest.approx(arrays.ss_error[index], rel=1e-12)


def test_many_data_sets_in_one_call() -> None:
    """Power analysis tests thousands of data sets at once: p_gg is finite for all of them,
    and under the null its rejection rate is near the nominal level (it corrects the
    liberal uncorrected test on non-spherical data)."""
    rng = np.random.default_rng(16)
    mixing = np.diag([0.3, 0.5, 3.0, 0.3, 0.5, 3.0])  # unequal variances, no cell effects
    y = rng.normal(size=(4000, 12, 6)) @ mixing
    arrays = rm_anova_cells(y, (3, 2), ("A", "B"))
    assert arrays.p_gg.shape == (4000, 3)
    assert np.all(np.isfinite(arrays.p_gg)) and np.all(np.isfinite(arrays.p_hf))
    uncorrected, corrected = (np.mean(p[:, 0] < 0.05) for p in (arrays.p, arrays.p_gg))
    assert corrected < uncorrected
    assert abs(corrected - 0.05) < 4 * math.sqrt(0.05 * 0.95 / 4000)
