"""The impedances the 1-DOF task's environments render at the handle, for the passivity
prediction of ``study plan --stability`` (:attr:`~study.environments.contract.EnvironmentSpec
.impedances`): ``H(z)``, the force pushing the handle back per metre of sampled position."""

from __future__ import annotations

from typing import Callable

import numpy as np

from study.stability.passivity import wall_impedance
from study.stability.switching import environment_step

__all__ = ["virtual_wall", "switched_environment"]

Impedance = Callable[[np.ndarray], np.ndarray]


def virtual_wall(config, period_s: float) -> dict[str, Impedance]:
    """The wall, ``K + B (1 - 1/z) / T``; with a spring-damper coupling ``(K_c, B_c)`` the two
    in series, ``H_c H_w / (H_c + H_w)`` (each sampled as the wall is; the massless proxy
    between them)."""
    T = period_s
    wall = wall_impedance(config.stiffness, config.damping, T)
    if config.coupling is None:
        return {"wall": wall}
    coupling = wall_impedance(config.coupling.stiffness, config.coupling.damping, T)

    def rendered(z):
        hw, hc = wall(z), coupling(z)
        total = hw + hc
        return hw * hc / (total + (total == 0))  # both zero: nothing rendered
    return {"wall": rendered}


def switched_environment(config, period_s: float) -> dict[str, Impedance]:
    """Each of 002's environments behind its coupling, in contact, as the task renders it
    (:mod:`study.environments.switched`): the sampled velocity ``v = (1 - 1/z) x / T`` drives
    the environment's exact discretisation through the coupled velocity ``y = c (v - x2 / b*)``,
    ``c = 1 / (1 + B1 / b*)``, and the handle is pushed back by ``x2 + B1 y``."""
    out = {}
    for label, env in (("A", config.a), ("B", config.b)):
        c = 1.0 / (1.0 + env.B1 / config.coupling_damping)
        a, g = environment_step(env, period_s)
        # z_{k+1} = (a - g c/b* e1') z_k + g c v_k; F_k = (1 - B1 c / b*) x2_k + B1 c v_k
        a_v = a - np.outer(g, [c / config.coupling_damping, 0.0])
        b_v = g * c
        c_v = np.array([1.0 - env.B1 * c / config.coupling_damping, 0.0])
        d_v = env.B1 * c

        def rendered(z, a_v=a_v, b_v=b_v, c_v=c_v, d_v=d_v):
            z = np.asarray(z, dtype=complex)
            flat = z.ravel()
            per_velocity = np.array([c_v @ np.linalg.solve(zk * np.eye(2) - a_v, b_v) + d_v
                                     for zk in flat])
            return (per_velocity * (1.0 - 1.0 / flat) / period_s).reshape(z.shape)
        out[label] = rendered
    return out
