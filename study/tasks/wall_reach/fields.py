"""What a wall-reach trial records per controller sample and reports per trial."""

from __future__ import annotations

from study.participants.perception import WallFeatures

__all__ = ["STATE_FIELDS", "MEASURES"]

STATE_FIELDS: tuple[tuple[str, str], ...] = (
    ("position_m", "Handle position (true), m"),
    ("velocity_m_s", "Handle velocity (true), m/s"),
    ("measured_position_m", "Encoder position, m"),
    ("estimated_velocity_m_s", "Filtered differentiated encoder velocity, m/s"),
    ("hand_target_m", "Equilibrium point of the hand impedance, m"),
    ("hand_force_n", "Force of the hand on the handle, N (positive toward the wall)"),
    ("command_force_n", "Force computed by the virtual environment, N"),
    ("motor_force_n", "Motor force after saturation, N"),
    ("penetration_m", "Handle position beyond the wall surface, m"),
    ("proxy_m", "Position of the wall proxy, m"),
)
"""Per-sample fields of the device state topic, with units."""

MEASURES: tuple[str, ...] = (*WallFeatures._fields, "movement_time_s")
"""Summary measures of a wall-reach trial, in ``trials.csv`` order."""
