"""Transparency of a haptic display, 001's measure: ``G_T = F_M / F_D``, the force measured at
the handle over the force the virtual environment asked for, and its bandwidth.

001 (``001_4e2ed895d99ab215.txt``) defines transparency as the ratio of transmitted to simulated
impedance; with the hand and the handle at one point this is the ratio of the measured to the
desired force. Its bandwidth is "the +-3 dB crossover frequency from 0 dB" of that ratio: the
lowest frequency at which ``|G_T|`` leaves the band of +-3 dB around unity, upwards (a resonance)
or downwards (a roll-off). 001 excites the display with a 4 N force chirp whose frequency ramps
linearly from 0 to 100 Hz over 30 s (:func:`linear_chirp`) and reads 7 Hz without and 35 Hz with
its adaptive cancellation of the arm's dynamics (Fig. 7).

The ratio is estimated from the two recorded signals by Welch's averaged cross-spectra (the H1
estimator ``G = P_DM / P_DD``, which is unbiased by noise on the measured force) with the
magnitude-squared coherence ``|P_DM|^2 / (P_DD P_MM)``: a bin whose coherence is below a threshold
is not trusted (the chirp did not excite it, or the display is not linear there) and cannot set
the bandwidth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from study.errors import StudyError

__all__ = ["TransparencyEstimate", "estimate_transparency", "crossover_bandwidth",
           "linear_chirp", "BAND_DB", "MIN_COHERENCE", "PUBLISHED_BANDWIDTH_HZ"]

BAND_DB = 3.0
"""Half-width of 001's band around 0 dB, dB."""
MIN_COHERENCE = 0.9
"""Coherence below which a frequency bin of the estimate is not trusted (a common threshold of
frequency-response identification; estimate)."""
PUBLISHED_BANDWIDTH_HZ = {"none": 7.0, "adaptive": 35.0}
"""001's Fig. 7: the crossover of the uncompensated and of the adaptively compensated PHANTOM, Hz."""


@dataclass(frozen=True)
class TransparencyEstimate:
    """A transparency transfer function estimated from recorded forces.

    Attributes
    ----------
    frequency_hz : numpy.ndarray
        Frequency of each bin, Hz.
    response : numpy.ndarray
        ``G_T`` per bin (complex, dimensionless).
    coherence : numpy.ndarray
        Magnitude-squared coherence of desired and measured force per bin (0 to 1).
    band_hz : tuple of float
        The frequencies the estimate is read over (the excitation's band), Hz.
    bandwidth_hz : float
        001's bandwidth: the lowest frequency at which ``|G_T|`` leaves +-3 dB, interpolated
        between bins, Hz (:func:`crossover_bandwidth`: a lower bound when an untrusted bin came
        first, NaN when none of the band is trusted).
    within_band : bool
        Whether ``|G_T|`` stayed within +-3 dB over the whole band.
    direction : str
        ``"above"`` or ``"below"``: which side of the band ``|G_T|`` left by; ``"coherence"``:
        the reading stopped at an untrusted bin; ``""``: it reached the band's top.
    """

    frequency_hz: np.ndarray
    response: np.ndarray
    coherence: np.ndarray
    band_hz: tuple[float, float]
    bandwidth_hz: float
    within_band: bool
    direction: str

    @property
    def magnitude_db(self) -> np.ndarray:
        """``20 log10 |G_T|`` per bin, dB."""
        with np.errstate(divide="ignore"):
            return 20.0 * np.log10(np.abs(self.response))

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase of ``G_T`` per bin, unwrapped over the finite bins, degrees (NaN elsewhere)."""
        angle = np.angle(self.response)
        finite = np.isfinite(angle)
        out = np.full(angle.shape, np.nan)
        out[finite] = np.degrees(np.unwrap(angle[finite]))
        return out

    def gain_db(self, frequency_hz: float) -> float:
        """``|G_T|`` at a frequency inside the band, dB (NaN outside it or where it is zero)."""
        if not self.band_hz[0] <= frequency_hz <= self.band_hz[1]:
            return math.nan
        g = abs(self.at(frequency_hz))
        return 20.0 * math.log10(g) if g > 0.0 else math.nan

    @property
    def trusted(self) -> np.ndarray:
        """Bins inside the band whose coherence reaches :data:`MIN_COHERENCE`."""
        f = self.frequency_hz
        return (f >= self.band_hz[0]) & (f <= self.band_hz[1]) & (self.coherence >= MIN_COHERENCE)

    def at(self, frequency_hz: float) -> complex:
        """``G_T`` at a frequency, interpolated linearly between bins (real and imaginary)."""
        f = self.frequency_hz
        return complex(np.interp(frequency_hz, f, self.response.real)
                       + 1j * np.interp(frequency_hz, f, self.response.imag))


def linear_chirp(t_s: np.ndarray, amplitude: float, f0_hz: float, f1_hz: float,
                 duration_s: float) -> np.ndarray:
    """001's force chirp: ``A sin(2 pi (f0 t + (f1 - f0) t^2 / (2 T)))``, the frequency ramping
    linearly from ``f0`` to ``f1`` over ``T`` (units of ``amplitude``, N for 001's 4 N)."""
    t = np.asarray(t_s, dtype=float)
    phase = 2.0 * math.pi * (f0_hz * t + (f1_hz - f0_hz) * t * t / (2.0 * duration_s))
    return amplitude * np.sin(phase)


def crossover_bandwidth(frequency_hz: np.ndarray, magnitude_db: np.ndarray,
                        coherence: np.ndarray, band_hz: tuple[float, float],
                        band_db: float = BAND_DB,
                        min_coherence: float = MIN_COHERENCE) -> tuple[float, bool, str]:
    """001's ``+-band_db`` crossover from 0 dB, read upwards from the band's bottom.

    The bins of the band are read in order until ``|magnitude_db|`` reaches ``band_db`` or a
    bin's coherence falls below ``min_coherence`` (the estimate cannot say more there).

    Returns
    -------
    bandwidth_hz : float
        The crossing, linearly interpolated between the last bin inside the band and the first
        outside it (a first bin already outside gives its own frequency); without a crossing, the
        last bin read (a lower bound: see ``direction``). NaN if the band's first bin is not
        trusted.
    within_band : bool
        True if the whole band was read without a crossing.
    direction : str
        ``"above"`` or ``"below"`` (the crossing's side), ``"coherence"`` (stopped by an
        untrusted bin: the bandwidth is at least the value given) or ``""`` (the band's top).
    """
    f = np.asarray(frequency_hz, dtype=float)
    m = np.asarray(magnitude_db, dtype=float)
    c = np.asarray(coherence, dtype=float)
    inside = np.flatnonzero((f >= band_hz[0]) & (f <= band_hz[1]))
    previous = None
    for i in inside:
        if not (c[i] >= min_coherence and np.isfinite(m[i])):
            if previous is None:
                return math.nan, False, "coherence"
            return float(f[previous]), False, "coherence"
        if abs(m[i]) >= band_db:
            side = "above" if m[i] > 0 else "below"
            if previous is None:
                return float(f[i]), False, side
            edge = band_db if m[i] > 0 else -band_db
            share = (edge - m[previous]) / (m[i] - m[previous])
            return float(f[previous] + share * (f[i] - f[previous])), False, side
        previous = i
    if previous is None:
        return math.nan, False, "coherence"
    return float(f[previous]), True, ""


def estimate_transparency(desired: np.ndarray, measured: np.ndarray, rate_hz: float, *,
                          band_hz: tuple[float, float], resolution_hz: float = 1.0,
                          band_db: float = BAND_DB) -> TransparencyEstimate:
    """``G_T = F_M / F_D`` from sampled forces, by Welch's cross-spectra, with its coherence and
    001's bandwidth.

    Parameters
    ----------
    desired, measured : numpy.ndarray
        The force the virtual environment asked for and the force measured at the handle, N,
        one value per controller sample (the same length, at least two segments long).
    rate_hz : float
        Sampling rate, Hz.
    band_hz : tuple of float
        The excitation's band (a chirp's start and end frequency), Hz: the bandwidth is read
        there only. Its top must lie below the Nyquist frequency.
    resolution_hz : float
        Frequency resolution of the estimate (Welch segments of ``1 / resolution_hz`` s, Hann
        window, half overlap), Hz.
    band_db : float
        Half-width of the band around 0 dB, dB (001: 3).

    Raises
    ------
    study.errors.StudyError
        Signals of different length, too short, not finite, a band beyond Nyquist or one the
        resolution cannot resolve.
    """
    from scipy import signal

    d = np.asarray(desired, dtype=float).ravel()
    m = np.asarray(measured, dtype=float).ravel()
    if d.shape != m.shape:
        raise StudyError(f"transparency: desired and measured force have {d.size} and {m.size} "
                         "samples; they must be equally long")
    if not (np.isfinite(d).all() and np.isfinite(m).all()):
        raise StudyError("transparency: the forces hold NaN or infinite samples (an unstable "
                         "or unfinished trial)")
    if not rate_hz > 0:
        raise StudyError(f"transparency: sampling rate {rate_hz} Hz must be positive")
    low, high = (float(b) for b in band_hz)
    nyquist = rate_hz / 2.0
    if not 0.0 <= low < high:
        raise StudyError(f"transparency: band {low:g}-{high:g} Hz must rise from 0 Hz or more")
    if high >= nyquist:
        raise StudyError(f"transparency: band top {high:g} Hz is not below the Nyquist frequency "
                         f"{nyquist:g} Hz of {rate_hz:g} Hz sampling")
    nperseg = int(round(rate_hz / resolution_hz))
    if nperseg < 8 or 2 * nperseg > d.size:
        raise StudyError(f"transparency: {d.size} samples at {rate_hz:g} Hz are too few for a "
                         f"{resolution_hz:g} Hz resolution (two segments of {nperseg} needed)")
    f, p_dd = signal.welch(d, fs=rate_hz, nperseg=nperseg)
    _, p_mm = signal.welch(m, fs=rate_hz, nperseg=nperseg)
    _, p_dm = signal.csd(d, m, fs=rate_hz, nperseg=nperseg)
    with np.errstate(divide="ignore", invalid="ignore"):
        response = np.where(p_dd > 0, p_dm / p_dd, np.nan + 0j)
        coherence = np.where((p_dd > 0) & (p_mm > 0), np.abs(p_dm) ** 2 / (p_dd * p_mm), 0.0)
    # the DC bin carries the signals' means, not the chirp: read from the first bin above it
    band = (max(low, float(f[1])), high)
    coherence = np.clip(coherence, 0.0, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        magnitude_db = 20.0 * np.log10(np.abs(response))
    bw, within, side = crossover_bandwidth(f, magnitude_db, coherence, band, band_db)
    return TransparencyEstimate(f, response, coherence, band, bw, within, side)
