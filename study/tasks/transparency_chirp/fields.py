"""What a transparency-chirp trial records per controller sample and reports per trial."""

from __future__ import annotations

__all__ = ["STATE_FIELDS", "MEASURES", "DESIRED_FIELD", "MEASURED_FIELD"]

DESIRED_FIELD = "desired_force_n"
"""The field of the desired force F_D (what ``study lab transparency`` reads)."""
MEASURED_FIELD = "measured_force_n"
"""The field of the measured force F_M."""

STATE_FIELDS: tuple[tuple[str, str], ...] = (
    (DESIRED_FIELD, "Desired force F_D along the chirp's direction: chirp and virtual springs, N"),
    (MEASURED_FIELD, "Force F_M of the handle on the hand along the chirp's direction, as the "
                     "handle's force sensor reads it, N"),
    ("position_m", "Handle displacement from its start along the chirp's direction (true), m"),
    ("cancellation_force_n", "Handle force of the compensation stages' torques along the "
                             "chirp's direction, N"),
    ("estimate_error_1", "Torque error of the adaptive estimate relative to the true parameters' "
                       "torque over the arm's reference states (NaN without the stage)"),
    ("damping_estimate_1_n_m_s_per_rad", "Adaptive estimate of joint 1's damping and friction, N m s/rad"),
    ("damping_estimate_2_n_m_s_per_rad", "Adaptive estimate of joint 2's damping and friction, N m s/rad"),
    ("damping_estimate_3_n_m_s_per_rad", "Adaptive estimate of joint 3's damping and friction, N m s/rad"),
    ("stiffness_estimate_1_n_m_per_rad", "Adaptive estimate of joint 1's stiffness, N m/rad"),
    ("stiffness_estimate_2_n_m_per_rad", "Adaptive estimate of joint 2's stiffness, N m/rad"),
    ("stiffness_estimate_3_n_m_per_rad", "Adaptive estimate of joint 3's stiffness, N m/rad"),
    *((f"encoder_angle_{j}_rad", f"Encoder angle of device joint {j}, rad") for j in (1, 2, 3)),
    *((f"motor_torque_{j}_n_m", f"Motor torque of device joint {j} applied from this sample to the "
                            "next (saturated), N m") for j in (1, 2, 3)),
    *((f"stage_torque_{j}_n_m", f"Torque of the controller chain's stages on device joint {j} "
                            "(the command without the environment's force), N m")
      for j in (1, 2, 3)),
    *((f"sensor_force_{a}_n", f"Force of the handle on the hand along world {a}, as the sensor "
                            "reads it, N") for a in "xyz"),
)
"""Per-sample fields of the arm state topic, with units (joints 1-3: the device's first three
joints, NaN for joints it does not have). The joint angles, torques and the sensor's force vector
are what 001's offline evaluation (:mod:`study.control.offline_cancellation`) reads."""

MEASURES: tuple[str, ...] = ("bandwidth_hz", "within_band", "gain_db_at_10hz",
                             "gain_db_at_30hz", "rms_force_error_n", "offline_bandwidth_hz",
                             "offline_estimate_error", "estimate_error", "estimate_run_error",
                             "max_displacement_m")
"""Summary measures:

- ``bandwidth_hz``: 001's +-3 dB bandwidth of ``G_T = F_M / F_D`` in closed loop, Hz (a lower
  bound where the coherence gave out first; the chirp's top when ``within_band`` is 1);
- ``gain_db_at_10hz``, ``gain_db_at_30hz``: ``|G_T|`` there, dB;
- ``rms_force_error_n``: RMS of ``F_D - F_M``, N;
- ``offline_bandwidth_hz``: the bandwidth of ``(F_M + f_P_hat) / F_D`` by 001's own offline
  evaluation of this recording (:mod:`study.control.offline_cancellation`), Hz, and
  ``offline_estimate_error`` its parameters' torque error (fraction);
- ``estimate_error``, ``estimate_run_error``: the adaptive stage's final estimate's torque error
  over the arm's reference states and over the states this run visited (fractions; NaN without
  the stage);
- ``max_displacement_m``: the largest handle displacement along the chirp, m."""
