"""Tests of the passivity numerics (study.stability.passivity) and the coupling designer.

References: Colgate's closed form b > KT/2 + |B| (Eq. 3 of 000, Eq. 2 of 004); the example of
000 (b = 10 N s/m, T = 0.02 s, K = 1000 N/m, B = 20 N s/m: the bare wall is not passive, its
published third-order coupling meets Eq. 12); Remark 1 of 000 (a coupling D + d z/(z - 1), whose
Eq. 12 function has the closed form (D - T/(2b))(1 - cos theta)/T + d/T on the unit circle); the
joint limits of 003 (41, 29 and 7 N m/rad from joint damping 0.0205, 0.0145 and 0.0035 N m s at
T = 1 ms).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from study.errors import StudyError
from study.stability import (EXAMPLE_000, admittance_error, coupling_margin, design_coupling,
                             max_passive_stiffness, passivity_margin, wall_impedance)


@pytest.mark.parametrize("b, T, K, B", [(10.0, 0.02, 1000.0, 20.0), (0.5, 1e-3, 1000.0, 0.0),
                                        (1.0, 1e-3, 100.0, -0.5), (0.0035, 1e-3, 7.0, 0.0),
                                        (2.0, 1e-4, 0.0, 1.0)])
def test_the_wall_margin_is_colgates_closed_form(b, T, K, B):
    assert passivity_margin(b, T, wall_impedance(K, B, T)) == pytest.approx(
        b - K * T / 2 - abs(B), abs=1e-9 * max(1.0, b))


def test_the_example_wall_of_000_is_not_passive():
    e = EXAMPLE_000
    assert passivity_margin(e.b, e.T, wall_impedance(e.K, e.B, e.T)) == pytest.approx(-20.0)
    assert max_passive_stiffness(e.b, e.T, e.B) == pytest.approx(-1000.0)  # |B| > b: no K


def test_joint_limits_of_003_from_their_damping():
    for b, limit in ((0.0205, 41.0), (0.0145, 29.0), (0.0035, 7.0)):
        assert max_passive_stiffness(b, 1e-3) == pytest.approx(limit)
        assert passivity_margin(b, 1e-3, wall_impedance(limit, 0.0, 1e-3)) == pytest.approx(0.0, abs=1e-12)


def test_the_margin_is_accurate_near_zero_frequency():
    """A low-passed stiffness ``K (1 - a) z / (z - a)`` lags, and its worst case is w -> 0,
    where the expression is 0/0. Reference: its limit there, from ``Im H ~ -K a wT / (1 - a)``
    and ``cot(wT/2) ~ 2 / wT``: ``b - (T/2) K (1 + a) / (1 - a)``."""
    b, T, K, a = 1.0, 1e-3, 1000.0, 0.999
    low_passed = lambda z: K * (1 - a) * z / (z - a)  # noqa: E731
    assert passivity_margin(b, T, low_passed) == pytest.approx(
        b - 0.5 * T * K * (1 + a) / (1 - a), rel=1e-6)


def test_the_published_coupling_meets_eq_12():
    e = EXAMPLE_000
    margin = coupling_margin(e.num, e.den, e.T, e.b)
    assert 4.3 < margin < 4.4  # positive: the condition holds (an independent grid gives 4.35)
    z = np.exp(1j * np.linspace(0.0, np.pi, 200001))
    c = np.polyval(e.num, z) / np.polyval(e.den, z)
    direct = ((z - 1) / (e.T * z) * (c - e.T / (2 * e.b))).real[1:]  # z = 1 is 0 * inf here
    assert direct.min() == pytest.approx(margin, rel=1e-4)


@pytest.mark.parametrize("D, d", [(0.01, 0.05), (-0.01, 0.05), (0.0, 1e-4), (0.0005, 0.0)])
def test_remark_1_closed_form(D, d):
    T, b = 0.02, 10.0
    closed = d / T + 2.0 * min(0.0, D - T / (2 * b)) / T
    assert coupling_margin([D + d, -D], [1.0, -1.0], T, b) == pytest.approx(closed, abs=1e-12)


def test_remark_1_needs_d_above_its_threshold():
    """d must exceed T/b - 2D (for D below T/(2b)): just above it the margin is positive, just
    below negative (coupling_margin against the threshold read off Remark 1's closed form)."""
    T, b, D = 0.02, 10.0, 0.0002
    threshold = T / b - 2 * D
    assert coupling_margin([D + 1.01 * threshold, -D], [1.0, -1.0], T, b) > 0
    assert coupling_margin([D + 0.99 * threshold, -D], [1.0, -1.0], T, b) < 0


def test_poles_outside_or_on_the_circle_are_refused():
    T, b = 0.02, 10.0
    assert coupling_margin([1.0], [1.0, -1.5], T, b) == -math.inf            # pole at 1.5
    assert coupling_margin([1.0, 0.0], [1.0, -2.0, 1.0], T, b) == -math.inf  # double pole at 1
    assert coupling_margin([1.0], [1.0, 0.0, 1.0], T, b) == -math.inf       # poles at +-j
    assert coupling_margin([0.1, 0.0], [1.0, -1.0], T, b) > 0                # single pole at 1


@pytest.mark.parametrize("call, fragment", [
    (lambda: coupling_margin([1.0, 0.0, 0.0], [1.0, -0.5], 0.02, 10.0), "not proper"),
    (lambda: coupling_margin([1.0], [0.0, 0.0], 0.02, 10.0), "denominator is zero"),
    (lambda: coupling_margin([1.0], [1.0, 0.5], 0.0, 10.0), "T must be a finite number"),
    (lambda: passivity_margin(10.0, -1.0, wall_impedance(1, 0, 1)), "T must be"),
    (lambda: max_passive_stiffness(0.0, 1e-3), "damping b must be"),
    (lambda: coupling_margin([float("nan")], [1.0], 0.02, 10.0), "finite coefficients"),
])
def test_bad_input_is_one_message(call, fragment):
    with pytest.raises(StudyError, match=fragment):
        call()


def test_the_designer_meets_eq_12_and_is_compared_with_the_published_example():
    """The designed coupling meets Eq. 12 (its exact margin is positive) and its weighted error,
    on the same reading of Eq. 9-11 and the same weight, is no larger than the published
    coupling's (the published gamma of 23.45 is ten times less: 000's weight lost its denominator
    in the OCR, see study.stability.coupling_design)."""
    e = EXAMPLE_000
    design = design_coupling(e.b, e.T, e.K, e.B, order=3, starts=1)
    assert design.margin > 0
    assert coupling_margin(design.num, design.den, e.T, e.b) == pytest.approx(design.margin)
    assert np.roots(design.den)[np.argmin(np.abs(np.roots(design.den) - 1))] == pytest.approx(1.0)
    published = admittance_error(e.num, e.den, e.K, e.B, e.T)
    assert design.gamma == pytest.approx(admittance_error(design.num, design.den, e.K, e.B, e.T))
    assert design.gamma <= published
    assert 10 < published / e.gamma < 11 and 100 < design.gamma < published
    assert design.wall_margin == pytest.approx(-20.0)


def test_admittance_error_of_no_coupling_is_zero_and_grows_with_compliance():
    """Reference: with C = 0 the display renders H itself (error 0); a stiffer coupling (less
    compliance) renders the wall more faithfully."""
    T, K, B = 0.02, 1000.0, 20.0
    assert admittance_error([0.0], [1.0], K, B, T) == 0.0
    soft = admittance_error([0.01], [1.0], K, B, T)
    stiff = admittance_error([0.001], [1.0], K, B, T)
    assert 0 < stiff < soft


def test_a_given_coupling_is_judged_as_a_designed_one():
    """evaluate_coupling of 000's published coupling: the margin and error of the functions it
    stands on, no start tried, and the bare wall's margin b - KT/2 - |B| (-20 N s/m)."""
    from study.stability import evaluate_coupling

    e = EXAMPLE_000
    judged = evaluate_coupling(e.num, e.den, e.b, e.T, e.K, e.B)
    assert judged.margin == coupling_margin(e.num, e.den, e.T, e.b) > 0
    assert judged.gamma == admittance_error(e.num, e.den, e.K, e.B, e.T)
    assert (judged.starts, judged.feasible) == (0, 1)
    assert judged.wall_margin == pytest.approx(e.b - e.K * e.T / 2 - abs(e.B))
    outside = evaluate_coupling((1.0,), (1.0, -1.5), e.b, e.T, e.K, e.B)
    assert outside.margin == -math.inf and outside.feasible == 0


def test_no_coupling_of_000s_form_goes_below_the_integrators_floor():
    """Reference: the error at z = 1 computed by hand. A coupling with Remark 1's pole at z = 1
    renders nothing there, so under the platform's reading its error there is K |W(1)|
    (0.13 K with W = (0.1 z + 0.03)/z), and at least 0.13 K / 4 for any stable monic
    denominator of W up to the second order (drawn at random here): 000's 23.45 lies below."""
    from study.stability import integrator_floor

    e = EXAMPLE_000
    assert integrator_floor(e.K) == pytest.approx(0.13 * e.K)
    assert admittance_error(e.num, e.den, e.K, e.B, e.T) >= integrator_floor(e.K)
    c_den_at_1 = np.polyval(e.den, 1.0)
    assert abs(c_den_at_1) < 1e-12  # Remark 1's pole
    floor = integrator_floor(e.K, any_denominator=2)
    assert floor == pytest.approx(32.5) and floor > e.gamma
    rng = np.random.default_rng(0)
    for _ in range(2000):
        radius, angle = rng.uniform(0, 1, 2) * (1.0, np.pi)
        pair = np.poly(radius * np.exp([1j * angle, -1j * angle])).real
        real = np.poly(rng.uniform(-1, 1, 2))
        for denominator in (pair, real, np.poly(rng.uniform(-1, 1, 1)), [1.0]):
            w1 = abs(np.polyval([0.1, 0.03], 1.0) / np.polyval(denominator, 1.0))
            assert e.K * w1 >= floor
    # the floor is tight: a double root near -1 comes within 0.1 % of it
    w1 = abs(np.polyval([0.1, 0.03], 1.0) / np.polyval(np.poly([-0.9995, -0.9995]), 1.0))
    assert e.K * w1 == pytest.approx(floor, rel=1e-3)
    with pytest.raises(StudyError, match="any_denominator"):
        integrator_floor(e.K, any_denominator=3)


def test_the_velocity_reading_of_000s_error():
    """Reference: the error at z = 1 by hand, ``|W(1)| |G(1) - 1 / C_v(1)|`` with
    ``G(1) = K T / epsilon + B`` and ``C_v(1) = lim (z - 1) C(z) / (T z)`` (the coupling's
    residue at its pole over T): the maximum over the circle is at least that, and near it."""
    from study.stability import velocity_admittance_error

    e = EXAMPLE_000
    gamma = velocity_admittance_error(e.num, e.den, e.K, e.B, e.T)
    rest = np.polydiv(e.den, [1.0, -1.0])[0]
    c_v1 = np.polyval(e.num, 1.0) / (np.polyval(rest, 1.0) * e.T)
    g1 = e.K * e.T / 1e-4 + e.B
    at_one = 0.13 * abs(g1 - g1 / (1.0 + g1 * c_v1))
    assert gamma >= at_one * (1 - 1e-9) and gamma == pytest.approx(at_one, rel=0.01)
    assert gamma > 1000 * e.gamma
    with pytest.raises(StudyError, match="pole at z = 1"):
        velocity_admittance_error([0.1], [1.0, -0.5], e.K, e.B, e.T)
