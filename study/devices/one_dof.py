"""A 1-DOF impedance-type haptic device ``M(s) = 1 / (m s + b)``.

The device of ``000_4f727094d1af32f1.txt`` (Eq. 2): a handle of mass ``m`` with physical
damping ``b``, driven by a motor force and by the hand holding it. The plant is continuous; the
controller samples it every ``T`` seconds, commands are held between samples (zero-order hold) and
the handle position reaches the controller only through a quantising encoder. Velocity is what a
real controller has: the backward difference of sampled positions, low-pass filtered.

The hand holding the handle is itself a linear impedance (mass, damping, stiffness about a moving
equilibrium point), so device and hand together form one linear second-order plant, which this
module discretises exactly for inputs held over a sample.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from scipy.linalg import expm

from study.devices.one_dof_config import OneDofDeviceConfig

__all__ = ["DiscretePlant", "discretise", "OneDofDevice"]


class DiscretePlant(NamedTuple):
    """Exact zero-order-hold discretisation of ``M x'' + B x' + K x = u``.

    State ``[x, v]`` advances as ``x+ = a11 x + a12 v + b1 u``, ``v+ = a21 x + a22 v + b2 u``.
    """

    a11: float
    """Position from position (1)."""
    a12: float
    """Position from velocity, s."""
    a21: float
    """Velocity from position, 1/s."""
    a22: float
    """Velocity from velocity (1)."""
    b1: float
    """Position from held force, m/N."""
    b2: float
    """Velocity from held force, m/(N s)."""


@lru_cache(maxsize=256)  # a participant's trials share one plant: expm once, not per trial
def discretise(mass_kg: float, damping_n_s_per_m: float, stiffness_n_per_m: float,
               period_s: float) -> DiscretePlant:
    """Discretise a mass-damper-spring plant exactly for a force held over one period.

    Parameters
    ----------
    mass_kg, damping_n_s_per_m, stiffness_n_per_m : float
        Total mass, damping and stiffness of the plant.
    period_s : float
        Sampling period T, s.

    Returns
    -------
    DiscretePlant
        ``expm`` of the augmented continuous system ``[[A, B], [0, 0]] T``.
    """
    a = np.array([[0.0, 1.0],
                  [-stiffness_n_per_m / mass_kg, -damping_n_s_per_m / mass_kg]])
    aug = np.zeros((3, 3))
    aug[:2, :2] = a
    aug[1, 2] = 1.0 / mass_kg
    phi = expm(aug * period_s)
    return DiscretePlant(phi[0, 0], phi[0, 1], phi[1, 0], phi[1, 1], phi[0, 2], phi[1, 2])


class OneDofDevice:
    """The device with a hand attached, stepped at the controller rate.

    Parameters
    ----------
    config : OneDofDeviceConfig
        Device parameters.
    period_s : float
        Controller period T, s.
    velocity_filter_hz : float
        Cut-off of the first-order low-pass applied to the differentiated encoder position, Hz.
    hand_mass_kg, hand_damping_n_s_per_m, hand_stiffness_n_per_m : float
        Impedance of the hand holding the handle; 0, 0, 0 for a free handle.
    """

    def __init__(self, config: OneDofDeviceConfig, period_s: float, velocity_filter_hz: float,
                 hand_mass_kg: float = 0.0, hand_damping_n_s_per_m: float = 0.0,
                 hand_stiffness_n_per_m: float = 0.0) -> None:
        self.config = config
        self.period_s = period_s
        self.hand_mass_kg = hand_mass_kg
        self.hand_damping = hand_damping_n_s_per_m
        self.hand_stiffness = hand_stiffness_n_per_m
        self.plant = discretise(config.mass + hand_mass_kg, config.damping + hand_damping_n_s_per_m,
                                hand_stiffness_n_per_m, period_s)
        self._vel_alpha = 1.0 - math.exp(-2.0 * math.pi * velocity_filter_hz * period_s)
        self.reset(0.0)

    def reset(self, position_m: float) -> None:
        """Put the handle at rest at ``position_m``."""
        self.x = position_m
        self.v = 0.0
        self.x_measured = self.quantise(position_m)
        self.v_estimated = 0.0

    def quantise(self, position_m: float) -> float:
        """Position as the encoder reports it, m."""
        res = self.config.encoder_resolution
        return round(position_m / res) * res

    def sample(self) -> tuple[float, float]:
        """Read the encoder and update the velocity estimate, as the controller does each tick.

        Returns
        -------
        x_measured : float
            Quantised position, m.
        v_estimated : float
            Filtered backward-difference velocity, m/s.
        """
        xq = self.quantise(self.x)
        raw = (xq - self.x_measured) / self.period_s
        self.v_estimated += self._vel_alpha * (raw - self.v_estimated)
        self.x_measured = xq
        return xq, self.v_estimated

    def saturate(self, force_n: float) -> float:
        """Motor force the amplifier can deliver, N."""
        limit = self.config.force_limit
        return limit if force_n > limit else -limit if force_n < -limit else force_n

    def step(self, motor_force_n: float, hand_target_m: float, hand_target_velocity_m_s: float,
             hand_push_n: float = 0.0) -> float:
        """Advance the continuous plant by one period with inputs held.

        Parameters
        ----------
        motor_force_n : float
            Motor force after saturation, held over the period, N.
        hand_target_m, hand_target_velocity_m_s : float
            Equilibrium point of the hand impedance and its velocity, held over the period.
        hand_push_n : float
            Force the hand adds beyond its impedance, held over the period, N (a force-driven
            hand: its impedance is then 0).

        Returns
        -------
        float
            Mean force the hand applied to the handle over the period, N (from the momentum the
            device mass gained that the motor and device damping do not explain).
        """
        p = self.plant
        u = (motor_force_n + self.hand_stiffness * hand_target_m
             + self.hand_damping * hand_target_velocity_m_s + hand_push_n)
        x, v = self.x, self.v
        x_new = p.a11 * x + p.a12 * v + p.b1 * u
        v_new = p.a21 * x + p.a22 * v + p.b2 * u
        # Impulse balance on the device alone over the period: m dv = (F_motor + F_hand) T - b dx.
        cfg = self.config
        hand_force = (cfg.mass * (v_new - v) + cfg.damping * (x_new - x)) / self.period_s - motor_force_n
        self.x, self.v = x_new, v_new
        return hand_force
