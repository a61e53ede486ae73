"""Perceptual features of a trial, computed from its simulated forces and motion.

These are what a participant can know about a wall after touching it: how much force it took to
push how far (felt stiffness) and how much the contact force buzzed (vibration). Both come from the
force the hand exchanged with the handle and the handle's motion, as a person senses them.
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import numpy as np

__all__ = ["WallFeatures", "wall_features", "CONTACT_DEPTH_M", "VIBRATION_BAND_HZ"]

CONTACT_DEPTH_M = 5e-4
"""Penetration beyond which a sample counts as contact, m (below it forces are impact noise)."""

VIBRATION_BAND_HZ = 20.0
"""Lower edge of the vibration band, Hz: voluntary force changes are slower than ~10 Hz, and
vibrotactile sensitivity rises above ~20 Hz (Bolanowski et al. 1988)."""

_MIN_CONTACT_SAMPLES = 20


@lru_cache(maxsize=8)
def _vibration_filter(rate_hz: float) -> np.ndarray:
    """Second-order sections of the second-order Butterworth high-pass at ``VIBRATION_BAND_HZ``
    for samples at ``rate_hz`` (designed once per rate: a trial only filters; callers must
    not write into it)."""
    from scipy.signal import butter

    return butter(2, VIBRATION_BAND_HZ, btype="highpass", fs=rate_hz, output="sos")


class WallFeatures(NamedTuple):
    """What a participant could perceive of one wall trial."""

    felt_stiffness_n_per_m: float
    """Slope of hand force against penetration in contact, N/m, from a least-squares fit of
    ``F = k d + c v + m a + f0``, so that neither damping nor the inertia the hand accelerates
    bias it (people tell stiffness from inertia and viscosity: Jones and Hunter 1990); 0 with
    too little contact."""
    vibration_rms_n: float
    """RMS of the hand force above ``VIBRATION_BAND_HZ`` during contact, N."""
    peak_force_n: float
    """Largest force the hand pushed with, N."""
    max_penetration_m: float
    """Deepest handle position beyond the wall surface, m."""
    contact_time_s: float
    """Time spent deeper than ``CONTACT_DEPTH_M``, s."""
    saturation_time_s: float
    """Time the motor force was at its limit, s (the wall was not rendered as specified)."""


def wall_features(push_force_n: np.ndarray, penetration_m: np.ndarray, velocity_m_s: np.ndarray,
                  period_s: float, saturated: np.ndarray | None = None) -> WallFeatures:
    """Features of one trial.

    Parameters
    ----------
    push_force_n : numpy.ndarray
        Force the hand applied to the handle, toward the wall positive, N, one per sample.
    penetration_m : numpy.ndarray
        Handle position beyond the wall surface (negative outside), m.
    velocity_m_s : numpy.ndarray
        Handle velocity, m/s.
    period_s : float
        Sample period, s.
    saturated : numpy.ndarray of bool, optional
        Samples in which the motor force was at its limit. There the device gives way instead of
        rendering the wall, so they do not enter the stiffness fit.
    """
    contact = penetration_m > CONTACT_DEPTH_M
    n_contact = int(np.count_nonzero(contact))
    fit = contact if saturated is None else contact & ~saturated
    n_fit = int(np.count_nonzero(fit))
    stiffness = 0.0
    vibration = 0.0
    if n_fit >= _MIN_CONTACT_SAMPLES:
        acceleration = np.gradient(velocity_m_s, period_s)
        design = np.column_stack([penetration_m[fit], velocity_m_s[fit], acceleration[fit],
                                  np.ones(n_fit)])
        coef, *_ = np.linalg.lstsq(design, push_force_n[fit], rcond=None)
        stiffness = max(float(coef[0]), 0.0)
    if n_contact >= _MIN_CONTACT_SAMPLES and push_force_n.size > 30:
        from scipy.signal import sosfiltfilt  # slow to import; needed per trial only

        high = sosfiltfilt(_vibration_filter(1.0 / period_s), push_force_n)
        vibration = float(np.sqrt(np.mean(high[contact] ** 2)))
    return WallFeatures(
        felt_stiffness_n_per_m=stiffness,
        vibration_rms_n=vibration,
        peak_force_n=float(np.max(push_force_n, initial=0.0)),
        max_penetration_m=float(max(np.max(penetration_m, initial=0.0), 0.0)),
        contact_time_s=n_contact * period_s,
        saturation_time_s=(0 if saturated is None else int(np.count_nonzero(saturated))) * period_s,
    )
