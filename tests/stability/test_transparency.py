"""The transparency estimate of 001 (``study.stability.transparency``) against the analytic
frequency response of a linear test system, and its bandwidth rule."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from study.errors import StudyError
from study.stability.transparency import (crossover_bandwidth, estimate_transparency,
                                          linear_chirp)

RATE = 1000.0


def _display(hand=(0.0, 2.0, 300.0), arm=(0.06, 0.5, 0.0)):
    """``G_T = Z_h / (Z_h + Z_a)`` of a 1-DOF display (arm mass, damping, stiffness) held by a
    hand impedance, as numerator and denominator of s."""
    (mh, bh, kh), (ma, ba, ka) = hand, arm
    return ([mh, bh, kh] if mh else [bh, kh]), [mh + ma, bh + ba, kh + ka]


def _chirp(duration=30.0, top=100.0):
    t = np.arange(int(duration * RATE)) / RATE
    return linear_chirp(t, 4.0, 0.0, top, duration)


def _respond(num, den, d):
    system = signal.cont2discrete((num, den), 1.0 / RATE, method="bilinear")
    _, m = signal.dlsim((system[0].ravel(), system[1], system[2]), d)
    return m.ravel()


def _exact_crossing(num, den, band_db=3.0):
    f = np.linspace(0.05, 100.0, 400001)
    _, h = signal.freqs(num, den, 2 * np.pi * f)
    db = 20 * np.log10(np.abs(h))
    return float(f[np.argmax(np.abs(db) >= band_db)])


def test_the_estimate_follows_the_analytic_response_of_a_linear_display() -> None:
    num, den = _display()
    d = _chirp()
    e = estimate_transparency(d, _respond(num, den, d), RATE, band_hz=(0.0, 100.0))
    ok = e.trusted
    in_band = (e.frequency_hz >= 1.0) & (e.frequency_hz <= 100.0)
    assert ok[in_band].mean() > 0.95
    _, h = signal.freqs(num, den, 2 * np.pi * e.frequency_hz[ok])
    # the bilinear discretisation warps frequency by under 0.1 % at 100 Hz; Welch's leakage
    # over a sweeping chirp costs a few tenths of a dB
    assert np.max(np.abs(e.magnitude_db[ok] - 20 * np.log10(np.abs(h)))) < 0.5
    assert np.max(np.abs(np.degrees(np.angle(e.response[ok] / h)))) < 5.0
    exact = _exact_crossing(num, den)
    assert e.bandwidth_hz == pytest.approx(exact, abs=0.3)  # 1 Hz bins, interpolated
    assert e.direction == "above" and not e.within_band  # the hand-arm resonance


def test_a_stiffer_grip_widens_the_bandwidth_as_the_analytic_response_says() -> None:
    d = _chirp()
    soft, stiff = _display(hand=(0.0, 2.0, 150.0)), _display(hand=(0.0, 2.0, 600.0))
    b_soft = estimate_transparency(d, _respond(*soft, d), RATE, band_hz=(0, 100)).bandwidth_hz
    b_stiff = estimate_transparency(d, _respond(*stiff, d), RATE, band_hz=(0, 100)).bandwidth_hz
    assert b_soft == pytest.approx(_exact_crossing(*soft), abs=0.3)
    assert b_stiff == pytest.approx(_exact_crossing(*stiff), abs=0.3)
    assert b_stiff > 1.5 * b_soft


def test_a_transparent_display_stays_in_the_band_to_the_chirps_top() -> None:
    d = _chirp(duration=10.0, top=60.0)
    rng = np.random.default_rng(1)
    e = estimate_transparency(d, d + 0.01 * rng.standard_normal(d.size), RATE,
                              band_hz=(0.0, 60.0))
    assert e.within_band and e.direction == ""
    assert e.bandwidth_hz == pytest.approx(60.0)
    assert np.max(np.abs(e.magnitude_db[e.trusted])) < 0.1


def test_untrusted_bins_stop_the_reading_and_give_a_lower_bound() -> None:
    f = np.arange(0.0, 11.0)
    magnitude = np.zeros_like(f)
    magnitude[8] = 6.0  # would be the crossing, but bin 5 is not trusted
    coherence = np.ones_like(f)
    coherence[5] = 0.2
    assert crossover_bandwidth(f, magnitude, coherence, (1.0, 10.0)) == (4.0, False,
                                                                        "coherence")
    coherence[1] = 0.2
    bw, within, side = crossover_bandwidth(f, magnitude, coherence, (1.0, 10.0))
    assert math.isnan(bw) and side == "coherence"
    coherence[:] = 1.0
    magnitude[:] = np.linspace(0.0, -5.0, f.size)  # -3 dB between bins 6 (-3.0) and 6
    bw, within, side = crossover_bandwidth(f, magnitude, coherence, (1.0, 10.0))
    assert bw == pytest.approx(6.0) and side == "below"


@pytest.mark.parametrize("kwargs, fragment", [
    ({"band_hz": (0.0, 600.0)}, "not below the Nyquist frequency 500 Hz"),
    ({"band_hz": (50.0, 10.0)}, "must rise"),
    ({"band_hz": (0.0, 100.0), "resolution_hz": 0.01}, "too few"),
])
def test_bad_estimates_are_refused(kwargs, fragment) -> None:
    d = _chirp(duration=5.0)
    with pytest.raises(StudyError, match=fragment):
        estimate_transparency(d, d, RATE, **kwargs)


def test_unequal_or_nonfinite_forces_are_refused() -> None:
    d = _chirp(duration=5.0)
    with pytest.raises(StudyError, match="equally long"):
        estimate_transparency(d, d[:-1], RATE, band_hz=(0, 100))
    bad = d.copy()
    bad[10] = np.nan
    with pytest.raises(StudyError, match="NaN"):
        estimate_transparency(d, bad, RATE, band_hz=(0, 100))
