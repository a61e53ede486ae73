"""002's switched virtual environments rendered on a 1-DOF device.

The environment is 002's (:mod:`study.stability.switching`): states ``x2`` (its spring's force)
and ``x3`` (its mass's velocity) driven by the coupled velocity ``y = (v - x2 / b*) / (1 + B1 /
b*)`` through the damper coupling ``b*``, with the device's force ``u = -(x2 + B1 y)``. In the
1-DOF task it sits behind a surface: while the measured handle is past ``position`` the handle's
velocity estimate ``v`` drives it; before the surface it is disconnected (``y = 0``, no force)
and relaxes. Between samples each regime's linear dynamics are integrated exactly with ``y``
held. Which regime runs is decided each sample by a
:class:`~study.stability.switching.SwitchScheduler`. Here the environment has an input, the
hand, so its guard reasons in energy: each regime's storage is the environment's own mechanical
energy, ``x2^2 / (2 K_i) + M_i x3^2 / 2`` (its spring and its mass), and the energy supplied is
the work the handle did on it through the coupling, ``-u v T`` per sample. A switch into ``i``
waits until ``i``'s energy is at most its value at ``i``'s last activation plus the work done
since: the switch itself may not create energy.
"""

from __future__ import annotations

import math

import numpy as np

from study.environments.switched_config import SwitchedEnvironmentConfig
from study.stability.switching import Environment002, SwitchScheduler, environment_step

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
    """

    def __init__(self, config: SwitchedEnvironmentConfig, period_s: float) -> None:
        self.config = config
        self.period_s = period_s
        self._envs = [_environment(config.a), _environment(config.b)]
        self._energy = [np.diag([0.5 / e.K, 0.5 * e.M]) for e in self._envs]
        self._steps = [environment_step(e, period_s) for e in self._envs]
        self.proxy_m = math.nan
        self.reset(0.0)

    def reset(self, handle_position_m: float) -> None:
        """The environment at rest, the scheduler at its start."""
        self._z = np.zeros(2)
        self._last = self._z
        self._k = 0
        c = self.config
        self._scheduler = SwitchScheduler(self._energy, c.guard, c.policy, c.request_period_s,
                                          self.period_s, np.zeros(2), rule_states=(0, 1))
        self._regime = self._scheduler.current
        self._work = 0.0  # done on the environment over the last period, J

    def force(self, x_m: float, v_m_s: float) -> float:
        """The force on the handle for this sample; the environment advances one period."""
        c = self.config
        x2, x3 = self._last = self._z
        contact = x_m >= c.position
        v = v_m_s if contact else 0.0
        self._regime = self._scheduler.tick(self._k, self._z, self._work)
        self._k += 1
        env = self._envs[self._regime]
        if contact:
            y = (v - x2 / c.coupling_damping) / (1.0 + env.B1 / c.coupling_damping)
            u = -(x2 + env.B1 * y)
        else:
            y = u = 0.0
        a, g = self._steps[self._regime]
        self._z = a @ self._z + g * y
        self._work = -u * v * self.period_s
        return float(u)

    def sample_values(self) -> dict[str, float]:
        """Regime and states of this sample (before the period's advance)."""
        return {"environment_regime_1": float(self._regime),
                "environment_spring_force_n": float(self._last[0]),
                "environment_velocity_m_s": float(self._last[1])}

    def measures(self) -> dict[str, float]:
        """Switches carried out, missed, and the longest wait, s (a request still pending at
        the end counts with the time it has waited)."""
        scheduler = self._scheduler
        waits = list(scheduler.delays_s)
        if scheduler.pending_since_s is not None:
            waits.append(self._k * self.period_s - scheduler.pending_since_s)
        return {"switches": float(len(scheduler.delays_s)),
                "missed_switches": float(scheduler.missed_switches),
                "max_switch_delay_s": float(max(waits)) if waits else 0.0}
