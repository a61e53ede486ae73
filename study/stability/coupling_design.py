"""Design of a virtual coupling: least weighted admittance error under the passivity condition.

``000_4f727094d1af32f1.txt`` (Sect. 4) asks for the coupling ``C(z)`` that minimises the
weighted admittance error gamma (Eq. 10-11) subject to its Eq. 12
(:func:`~study.stability.passivity.coupling_margin` > 0), and solves it with a
cone-complementarity LMI iteration over controllers ``C(z) = C~(z) + d z/(z - 1) + D`` (Eq. 13).

Reading of Eq. 9-11 used here (the OCR of 000 loses its fraction bars; the reading follows from
the units of Eq. 12, where ``C - T/(2b)`` is a compliance): the wall ``H(z) = K + B (z - 1)/(T z)``
maps the position it is given to force, the coupling ``C(z)`` maps the force to its stretch, so
the wall sees the handle's position less the stretch and the display renders

    H_c(z) = H(z) / (1 + H(z) C(z)),

and the error is ``gamma = max over the unit circle of |W(z) (H_c(z) - H(z))|``. The weight of
000's example has numerator ``0.1 z + 0.03``; its denominator is lost in the OCR, and ``z`` is
taken (|W| is then |0.1 z + 0.03| on the circle; an estimate).

The designer here is the named alternative to the LMI procedure: ``C(z) = N(z) / ((z - 1) P(z))``
of a given order (``N`` of degree ``order``, ``P`` of degree ``order - 1`` with real poles inside
the unit circle, so the integrator ``d z/(z - 1)`` that Remark 1 requires is always there),
minimising gamma over a frequency grid with SLSQP (the epigraph form: minimise t subject to
|error| <= t and to the margin of Eq. 12 >= 1e-3 / b, a thousandth of its scale, at every grid
frequency),
from several seeded starting points; the best coupling whose exact margin
(:func:`coupling_margin`) is positive is returned.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from study.errors import StudyError
from study.stability.passivity import (_check_damping, check_period, coupling_margin,
                                       max_passive_stiffness, proper_coupling)

__all__ = ["EXAMPLE_000", "PublishedCoupling", "CouplingDesign", "admittance_error",
           "no_force_error", "velocity_admittance_error", "integrator_floor", "design_coupling",
           "evaluate_coupling", "DEFAULT_WEIGHT", "POLE_SHIFT_000"]

DEFAULT_WEIGHT: tuple[tuple[float, ...], tuple[float, ...]] = ((0.1, 0.03), (1.0, 0.0))
"""``W(z) = (0.1 z + 0.03) / z``: the numerator of 000's example weight over ``z`` (estimate:
the OCR lost the denominator)."""


@dataclass(frozen=True)
class PublishedCoupling:
    """A published coupling design and the problem it solves."""

    b: float
    """Device damping, N s/m."""
    T: float
    """Sampling period, s."""
    K: float
    """Wall stiffness, N/m."""
    B: float
    """Wall damping, N s/m."""
    num: tuple[float, ...]
    """Numerator of ``C(z)``, descending powers of z."""
    den: tuple[float, ...]
    """Denominator of ``C(z)``."""
    gamma: float
    """The admittance error the paper reports (with its weight, whose denominator is lost)."""
    source: str


EXAMPLE_000 = PublishedCoupling(
    b=10.0, T=0.02, K=1000.0, B=20.0,
    num=(0.1, -0.0752, 0.0016, -0.0101), den=(1.0, -1.8407, 0.8444, -0.0037), gamma=23.45,
    source="000_4f727094d1af32f1.txt, Example 1 (third-order C(z) and gamma = 23.45)")
"""Example 1 of 000: a wall that Colgate's bound refuses (b = 10 < KT/2 + B = 30) made stable
by a third-order coupling."""


def _weight(weight: tuple[Sequence[float], Sequence[float]] | None):
    wnum, wden = DEFAULT_WEIGHT if weight is None else weight
    wnum, wden = proper_coupling(wnum, wden)
    if np.any(np.abs(np.roots(wden)) >= 1.0) if len(wden) > 1 else False:
        raise StudyError("the weight W(z) must be stable (its poles inside the unit circle)")
    return wnum, wden


def _grid(points: int) -> np.ndarray:
    return np.concatenate([[0.0], np.geomspace(1e-4, 1.0, points // 4) * math.pi,
                           np.linspace(0.0, math.pi, points)[1:]])


def admittance_error(num: Sequence[float], den: Sequence[float], K: float, B: float, T: float,
                     weight: tuple[Sequence[float], Sequence[float]] | None = None,
                     *, points: int = 4096) -> float:
    """The weighted error gamma of a coupling: ``max |W (H/(1 + H C) - H)|`` on the unit circle.

    Parameters
    ----------
    num, den : sequence of float
        The coupling ``C(z)`` (force -> stretch, m/N), descending powers of z.
    K, B : float
        The wall, N/m and N s/m.
    T : float
        Sampling period, s.
    weight : (numerator, denominator), optional
        ``W(z)``; default :data:`DEFAULT_WEIGHT`.
    points : int
        Frequencies of the grid (plus a log-spaced set near 0).

    Returns
    -------
    float
        gamma, N/m (the unit of the wall's stiffness, times W's).
    """
    T = check_period(T)
    _check_wall(K, B)
    num_c, den_c = proper_coupling(num, den)
    wnum, wden = _weight(weight)
    z = np.exp(1j * _grid(points))
    with np.errstate(divide="ignore", invalid="ignore"):
        gamma = float(np.max(_error(np.polyval(num_c, z), np.polyval(den_c, z), z, K, B, T,
                                    np.polyval(wnum, z) / np.polyval(wden, z))))
    if not math.isfinite(gamma):
        raise StudyError("1 + H(z) C(z) vanishes on the unit circle: this coupling cancels the "
                         "wall at some frequency, and the admittance error is unbounded")
    return gamma


def no_force_error(K: float, B: float, T: float,
                   weight: tuple[Sequence[float], Sequence[float]] | None = None,
                   *, points: int = 4096) -> float:
    """The weighted error of :func:`admittance_error` for a coupling that renders no force at
    all (``H_c = 0``, the limit of an ever more compliant coupling): ``max |W H|`` on the same
    grid, N/m. What a coupling's gamma is to be read against.

    Parameters
    ----------
    K, B, T, weight, points
        As for :func:`admittance_error`.
    """
    T = check_period(T)
    _check_wall(K, B)
    wnum, wden = _weight(weight)
    z = np.exp(1j * _grid(points))
    return float(np.max(np.abs(np.polyval(wnum, z) / np.polyval(wden, z) * _wall(z, K, B, T))))


POLE_SHIFT_000 = 1e-4
"""000's shift of the pole of its G(z) at z = 1 into the unit circle for the design (Example 1:
"we moved the pole by epsilon = 0.0001")."""


def velocity_admittance_error(num: Sequence[float], den: Sequence[float], K: float, B: float,
                              T: float,
                              weight: tuple[Sequence[float], Sequence[float]] | None = None,
                              *, shift: float = POLE_SHIFT_000, points: int = 4096) -> float:
    """The weighted error under the other reading of 000's Eq. 8-11: the admittance as 000's
    text defines it, from the handle's velocity to the force, ``G(z) = K T z / (z - 1 + shift)
    + B`` (the wall of Eq. 1 with its pole at z = 1 moved in by ``shift``, as 000's example
    says it did), the coupling in the same terms ``C_v(z) = C(z) (z - 1) / (T z)`` (``C`` maps
    force to stretch, Theorem 1), and ``gamma = max |W (G / (1 + G C_v) - G)|``, N s/m.

    Parameters
    ----------
    num, den : sequence of float
        The coupling ``C(z)``; its denominator must have Remark 1's root at z = 1.
    K, B, T, weight, points
        As for :func:`admittance_error`.
    shift : float
        How far the wall's pole is moved inside the unit circle (0 < shift < 1).

    Raises
    ------
    StudyError
        If ``C`` has no pole at z = 1, or ``shift`` is out of range.
    """
    T = check_period(T)
    _check_wall(K, B)
    if not 0.0 < shift < 1.0:
        raise StudyError(f"the pole's shift must lie in (0, 1), found {shift!r}")
    num_c, den_c = proper_coupling(num, den)
    rest, remainder = np.polydiv(den_c, [1.0, -1.0])
    if abs(remainder[-1]) > 1e-9 * np.max(np.abs(den_c)):
        raise StudyError("the velocity reading needs C(z) with Remark 1's pole at z = 1")
    wnum, wden = _weight(weight)
    z = np.exp(1j * _grid(points))
    g = K * T * z / (z - 1.0 + shift) + B
    c_v = np.polyval(num_c, z) / (np.polyval(rest, z) * T * z)  # (z - 1) cancelled
    w = np.polyval(wnum, z) / np.polyval(wden, z)
    return float(np.max(np.abs(w * (g / (1.0 + g * c_v) - g))))


def integrator_floor(K: float,
                     weight: tuple[Sequence[float], Sequence[float]] | None = None, *,
                     any_denominator: int = 0) -> float:
    """The least error of :func:`admittance_error` that any coupling with Remark 1's integrator
    can have: ``C`` is infinite at z = 1, so there the coupled wall ``H / (1 + H C)`` renders
    nothing and the error is the wall's own, ``|W(1)| H(1) = K |W(1)|``, N/m.

    With ``any_denominator = d`` (1 or 2) the weight's denominator is taken as unknown (000's
    OCR lost it): the floor is then the least over every stable monic denominator of degree up
    to ``d``, whose value at z = 1 is below ``2^d`` in magnitude, so ``|N_W(1)| / 2^d`` stands
    for ``|W(1)|``.

    (Under :func:`velocity_admittance_error` there is no such floor: the moved pole leaves
    ``G(1)`` finite and the coupling renders ``1 / C_v(1)`` there.)
    """
    wnum, wden = _weight(weight)
    if any_denominator:
        if any_denominator not in (1, 2):
            raise StudyError(f"any_denominator must be 0, 1 or 2, found {any_denominator!r}")
        w1 = abs(np.polyval(wnum, 1.0)) / 2.0 ** any_denominator
    else:
        w1 = abs(np.polyval(wnum, 1.0) / np.polyval(wden, 1.0))
    return float(w1 * K)


def _wall(z: np.ndarray, K: float, B: float, T: float) -> np.ndarray:
    """The wall ``H(z) = K + B (z - 1)/(T z)`` on the points ``z``."""
    return K + B * (z - 1.0) / (T * z)


def _check_wall(K: float, B: float) -> None:
    for name, v in (("K", K), ("B", B)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise StudyError(f"the wall's {name} must be a finite number >= 0, found {v!r}")


def _error(c_num: np.ndarray, c_den: np.ndarray, z: np.ndarray, K: float, B: float, T: float,
           w: np.ndarray) -> np.ndarray:
    """|W (H_c - H)| with ``H_c - H = -H^2 C / (1 + H C)``, written with C's numerator and
    denominator so that a pole of C (z = 1) gives its limit, ``-H``, without 0/0."""
    h = _wall(z, K, B, T)
    return np.abs(w * (-(h * h) * c_num / (c_den + h * c_num)))


@dataclass(frozen=True)
class CouplingDesign:
    """A designed coupling and how it does."""

    num: tuple[float, ...]
    """Numerator of ``C(z)``, descending powers of z."""
    den: tuple[float, ...]
    """Denominator of ``C(z)`` (its first root is z = 1)."""
    margin: float
    """Its margin of Eq. 12 (:func:`coupling_margin`), m/(N s); positive for a design (minus
    infinity, None in :meth:`as_dict`, for a checked coupling with a pole on or outside the
    unit circle)."""
    gamma: float
    """Its weighted admittance error (:func:`admittance_error`), N/m."""
    wall_margin: float
    """The bare wall's passivity margin ``b - KT/2 - |B|``, N s/m (negative: the wall alone is
    not passive and needs the coupling)."""
    starts: int
    """Starting points tried."""
    feasible: int = field(default=0)
    """Of which ended at a coupling meeting Eq. 12."""

    def as_dict(self) -> dict:
        """The design as plain JSON-ready values."""
        return {"num": list(self.num), "den": list(self.den),
                "margin": self.margin if math.isfinite(self.margin) else None,
                "gamma": self.gamma, "wall_margin": self.wall_margin, "starts": self.starts,
                "feasible": self.feasible}


def _coefficients(x: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Parameters -> (numerator, denominator): ``order - 1`` real poles through tanh (inside the
    unit circle), then the ``order + 1`` numerator coefficients."""
    poles = np.tanh(x[:order - 1])
    den = np.poly(np.concatenate([[1.0], poles]))
    return np.asarray(x[order - 1:], dtype=float), den


def design_coupling(b: float, T: float, K: float, B: float, order: int = 3,
                    weight: tuple[Sequence[float], Sequence[float]] | None = None,
                    *, starts: int = 8, seed: int = 0, points: int = 256) -> CouplingDesign:
    """The coupling of a given order with the least weighted admittance error under Eq. 12.

    Parameters
    ----------
    b : float
        Device damping, N s/m.
    T : float
        Sampling period, s.
    K, B : float
        The wall, N/m and N s/m.
    order : int
        Order of ``C(z)`` (1 to 8): its denominator is ``(z - 1)`` times ``order - 1`` real poles.
    weight : (numerator, denominator), optional
        ``W(z)``; default :data:`DEFAULT_WEIGHT`.
    starts : int
        Seeded starting points of the local optimisation (the first is the Remark-1 coupling
        ``D + d z/(z - 1)`` that just meets Eq. 12).
    seed : int
        Seed of the starting points.
    points : int
        Grid frequencies of the optimisation (the result is re-evaluated on a finer grid).

    Raises
    ------
    StudyError
        On bad input, or if no start ends at a coupling meeting Eq. 12.
    """
    from scipy.optimize import minimize

    b, T = _check_damping(b), check_period(T)
    if not (isinstance(order, int) and 1 <= order <= 8):
        raise StudyError(f"--order must be a whole number from 1 to 8, found {order!r}")
    _check_wall(K, B)
    wnum, wden = _weight(weight)
    theta = _grid(points)
    z = np.exp(1j * theta)
    w = np.polyval(wnum, z) / np.polyval(wden, z)
    compliance = T / (2.0 * b)

    def error(x: np.ndarray) -> np.ndarray:
        num, den = _coefficients(x, order)
        return _error(np.polyval(num, z), np.polyval(den, z), z, K, B, T, w)

    def margin(x: np.ndarray) -> np.ndarray:
        num, den = _coefficients(x, order)
        den2 = np.polydiv(den, [1.0, -1.0])[0]
        p = np.polyval(den2, z)
        return ((np.polyval(num, z) - compliance * (z - 1.0) * p) / (T * z * p)).real

    floor = 1e-3 / b  # a thousandth of the margin's scale, 1/b (C ~ T/b, F ~ C/T)
    rng = np.random.default_rng(seed)
    scale = max(float(np.max(error(_remark_1(order, compliance)))), 1e-12)
    best: tuple[float, np.ndarray, np.ndarray, float] | None = None
    feasible = 0
    for start in range(starts):
        x0 = _remark_1(order, compliance) if start == 0 else np.concatenate([
            rng.uniform(-2.0, 2.0, order - 1),
            compliance * rng.uniform(0.5, 20.0) * np.concatenate([[1.0], rng.normal(0.0, 0.3, order)])])
        t0 = float(np.max(error(x0))) / scale
        with np.errstate(divide="ignore", invalid="ignore"):
            result = minimize(
                lambda v: v[-1], np.concatenate([x0, [t0]]), method="SLSQP",
                constraints=[{"type": "ineq", "fun": lambda v: v[-1] - error(v[:-1]) / scale},
                             {"type": "ineq", "fun": lambda v: margin(v[:-1]) - floor}],
                options={"maxiter": 300, "ftol": 1e-10})
        num, den = _coefficients(result.x[:-1], order)
        if not np.all(np.isfinite(num)):
            continue
        m = coupling_margin(num, den, T, b)
        if m <= 0:
            continue
        try:
            gamma = admittance_error(num, den, K, B, T, (wnum, wden))
        except StudyError:  # cancels the wall somewhere: not a candidate
            continue
        feasible += 1
        if best is None or gamma < best[0]:
            best = (gamma, num, den, m)
    if best is None:
        raise StudyError(f"no coupling of order {order} meeting Eq. 12 was found from {starts} "
                         "starts; try another order or more starts")
    gamma, num, den, m = best
    wall = max_passive_stiffness(b, T, B)  # 2 (b - |B|) / T
    return CouplingDesign(tuple(map(float, num)), tuple(map(float, den)), float(m), float(gamma),
                          float(0.5 * T * (wall - K)), starts, feasible)


def evaluate_coupling(num: Sequence[float], den: Sequence[float], b: float, T: float, K: float,
                      B: float, weight: tuple[Sequence[float], Sequence[float]] | None = None
                      ) -> CouplingDesign:
    """A given coupling judged as :func:`design_coupling` judges its own: its margin of Eq. 12
    and its weighted admittance error, for the same problem.

    Parameters
    ----------
    num, den : sequence of float
        The coupling ``C(z)`` (force -> stretch, m/N), descending powers of z.
    b : float
        Device damping, N s/m.
    T : float
        Sampling period, s.
    K, B : float
        The wall, N/m and N s/m.
    weight : (numerator, denominator), optional
        ``W(z)``; default :data:`DEFAULT_WEIGHT`.

    Returns
    -------
    CouplingDesign
        With no start tried (``starts`` 0) and ``feasible`` 1 if the coupling meets Eq. 12.

    Raises
    ------
    StudyError
        On bad input, or if the coupling cancels the wall at some frequency.
    """
    margin = coupling_margin(num, den, T, b)
    gamma = admittance_error(num, den, K, B, T, weight)
    return CouplingDesign(tuple(num), tuple(den), margin, gamma,
                          0.5 * T * (max_passive_stiffness(b, T, B) - K), 0, int(margin > 0))


def _remark_1(order: int, compliance: float) -> np.ndarray:
    """Parameters of ``D + d z/(z - 1)`` with ``D = 0`` and ``d`` twice the least Eq. 12 needs
    (``d > T/b - 2D``): numerator ``d z^order``, the other poles at 0."""
    d = 4.0 * compliance
    return np.concatenate([np.zeros(order - 1), [d], np.zeros(order)])
