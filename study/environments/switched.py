"""002's switched virtual environments rendered on a 1-DOF device.

The environment is 002's (:mod:`study.stability.switching`): states ``x2`` (its spring's force)
and ``x3`` (its mass's velocity) driven by the coupled velocity ``y = (v - x2 / b*) / (1 + B1 /
b*)`` through the damper coupling ``b*``, with the device's force ``u = -(x2 + B1 y)``. In the
1-DOF task it sits behind a surface: while the measured handle is past ``position`` the handle's
velocity estimate ``v`` drives it; before the surface it is disconnected (``y = 0``, no force)
and relaxes. Between samples each regime's linear dynamics are integrated exactly with ``y``
held. Which regime runs is decided each sample by a
:class:`~study.stability.switching.SwitchScheduler`; its guard's storage is the Lyapunov
function of 002's closed loop with the trial's device and hand lumped (mass and damping; the
hand's stiffness left out: an estimate).
"""

from __future__ import annotations

import math

import numpy as np

from study.environments.contract import Plant
from study.environments.switched_config import SwitchedEnvironmentConfig
from study.stability.switching import Environment002, SwitchScheduler, closed_loop

__all__ = ["SwitchedEnvironment"]


def _environment(config) -> Environment002:
    return Environment002(M=config.M, K=config.K, B1=config.B1, B2=config.B2, B3=config.B3)


class SwitchedEnvironment:
    """One trial's switched environment (:class:`~study.environments.contract.ContactEnvironment`).

    Parameters
    ----------
    config : SwitchedEnvironmentConfig
        Environments, coupling, guard, policy and requests.
    period_s : float
        Controller period T, s.
    plant : Plant
        The device and hand, lumped, for the guard's storage.
    """

    def __init__(self, config: SwitchedEnvironmentConfig, period_s: float, plant: Plant) -> None:
        from scipy.linalg import expm

        self.config = config
        self.period_s = period_s
        self._envs = [_environment(config.a), _environment(config.b)]
        self._loops = [closed_loop(e, m=plant.mass_kg, b=plant.damping_n_s_m,
                                   b_coupling=config.coupling_damping) for e in self._envs]
        self._steps = []
        for e in self._envs:  # z = (x2, x3): z' = F z + g y, exact with y held (zero-order hold)
            big = np.zeros((3, 3))
            big[:2, :2] = [[-e.K / e.B2, -e.K], [1.0 / e.M, -e.B3 / e.M]]
            big[0, 2] = e.K
            m = expm(big * period_s)
            self._steps.append((m[:2, :2], m[:2, 2]))
        self.proxy_m = math.nan
        self.reset(0.0)

    def reset(self, handle_position_m: float) -> None:
        """The environment at rest, the scheduler at its start."""
        self._z = np.zeros(2)
        self._last = self._z
        self._k = 0
        c = self.config
        self._scheduler = SwitchScheduler(self._loops, c.guard, c.policy, c.request_period_s,
                                          self.period_s, np.zeros(3))
        self._regime = self._scheduler.current

    def force(self, x_m: float, v_m_s: float) -> float:
        """The force on the handle for this sample; the environment advances one period."""
        c = self.config
        x2, x3 = self._last = self._z
        contact = x_m >= c.position
        v = v_m_s if contact else 0.0
        self._regime = self._scheduler.tick(self._k, np.array([v, x2, x3]))
        self._k += 1
        env = self._envs[self._regime]
        if contact:
            y = (v - x2 / c.coupling_damping) / (1.0 + env.B1 / c.coupling_damping)
            u = -(x2 + env.B1 * y)
        else:
            y = u = 0.0
        a, g = self._steps[self._regime]
        self._z = a @ self._z + g * y
        return float(u)

    def sample_values(self) -> dict[str, float]:
        """Regime and states of this sample (before the period's advance)."""
        return {"environment_regime": float(self._regime),
                "environment_spring_force_n": float(self._last[0]),
                "environment_velocity_m_s": float(self._last[1])}

    def measures(self) -> dict[str, float]:
        """Switches carried out, missed, and the longest wait, s."""
        delays = self._scheduler.delays_s
        return {"switches": float(len(delays)),
                "missed_switches": float(self._scheduler.missed_switches),
                "max_switch_delay_s": float(max(delays)) if delays else 0.0}
