"""Virtual couplings between the handle and the virtual object.

Virtual couplings. 004 drives the object with a PD controller whose "gains have been normalized
with regard to the mass of the virtual object" (Sect. 3.1, Fig. 3), chosen "stiff enough with a
reasonable overshoot". :class:`PDCoupling` reads this as ``K = m w^2`` and ``B = 2 zeta m w``: the
object (mass ``m``) follows the handle as a second-order system of natural frequency ``w`` and
damping ratio ``zeta`` (overshoot ``exp(-pi zeta / sqrt(1 - zeta^2))``) whatever its mass. Gravity
acts on the object in the environment, outside the coupling (004, Sect. 3.1). The force on the
handle is ``K (x_o - x_h) + B (v_o - v_h)``; the environment applies the equal and opposite force
to the object. :class:`DamperCoupling` and :class:`SpringDamperCoupling` are the same element
with absolute gains (N s/m, N/m).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from study.control.batching import BatchedStage, as_batch, trial_rows
from study.control.contract import StageContext
from study.control.tick import Tick
from study.kernels import kernel

__all__ = ["DamperCoupling", "PDCoupling", "SpringDamperCoupling"]

@kernel
def _add_coupling(x_h, v_h, x_o, v_o, k, b, f, part):
    """The couplings' force on the handle, ``K (x_o - x_h) + B (v_o - v_h)``, into the port force
    and its coupling part."""
    for i in range(x_h.shape[0]):
        for r in range(3):
            fc = (v_o[i, r] - v_h[i, r]) * b[i] + (x_o[i, r] - x_h[i, r]) * k[i]
            f[i, r] += fc
            part[i, r] += fc


class _Coupling(BatchedStage):
    """Spring and damper between the handle and the object: ``f_h = K dx + B dv``."""

    @classmethod
    def build(cls, configs: Any, context: StageContext) -> _Coupling:
        """The stage of a chain (:class:`~study.control.contract.StageSpec`)."""
        return cls(configs)

    def __init__(self, configs: list[Any], single: bool, stiffness: Any, damping: Any) -> None:
        self._single = single
        self.config = configs[0]
        self._k = np.asarray(stiffness, dtype=float).reshape(-1)
        self._b = np.asarray(damping, dtype=float).reshape(-1)

    @property
    def coupling_stiffness_n_per_m(self) -> np.ndarray:
        """Coupling stiffness K per trial, N/m (N values): marks the stage as a coupling of the
        handle to the virtual object (:class:`~study.control.contract.Stage`)."""
        return self._k

    @property
    def stiffness(self) -> Any:
        """Coupling stiffness K, N/m (one per trial in a batch)."""
        return float(self._k[0]) if self._single else self._k

    @property
    def damping(self) -> Any:
        """Coupling damping B, N s/m (one per trial in a batch)."""
        return float(self._b[0]) if self._single else self._b

    def reset(self) -> None:
        """No state."""

    def force(self, x_h: Any, v_h: Any, x_o: Any, v_o: Any) -> np.ndarray:
        """Force on the handle, ``K (x_o - x_h) + B (v_o - v_h)``, N; the object receives its
        opposite."""
        trials = self._k.shape[0]
        force = np.zeros((trials, 3))
        _add_coupling(*(trial_rows(a, trials) for a in (x_h, v_h, x_o, v_o)), self._k,
                      self._b, force, np.zeros((trials, 3)))
        return self._view(force)

    def apply(self, w: Tick) -> None:
        """Add the coupling force to the port."""
        if not w.has_object:
            raise ValueError(f"{type(self).__name__} needs the virtual object's position and "
                             "velocity")
        _add_coupling(w.x_h, w.v_h, w.x_o, w.v_o, self._k, self._b, w.f,
                      w.force_coupling)


class PDCoupling(_Coupling):
    """PD coupling with gains normalised by the object mass: ``K = m w^2``, ``B = 2 zeta m w``.

    Parameters
    ----------
    configs : PDCouplingConfig or sequence of them
        Stage parameters, one per trial of the batch.
    object_mass_kg : float, sequence of float, or None
        Mass of the virtual object (per trial, or one for all), kg, used when a configuration's
        ``mass_kg`` is null.
    """

    @classmethod
    def build(cls, configs: Any, context: StageContext) -> PDCoupling:
        """The stage of a chain (:class:`~study.control.contract.StageSpec`)."""
        return cls(configs, context.object_mass_kg)

    def __init__(self, configs: Any, object_mass_kg: Any = None) -> None:
        configs, single = as_batch(configs)
        masses = np.broadcast_to(np.asarray(
            np.nan if object_mass_kg is None else object_mass_kg, dtype=float), len(configs))
        mass = np.array([c.mass_kg if c.mass_kg is not None else m
                         for c, m in zip(configs, masses)], dtype=float)
        if not np.all(mass > 0):
            raise ValueError("pd_coupling normalises its gains by the object mass: give mass_kg "
                             "or the environment's object mass")
        w = 2.0 * math.pi * np.array([c.natural_frequency_hz for c in configs])
        zeta = np.array([c.damping_ratio for c in configs])
        super().__init__(configs, single, mass * w * w, 2.0 * zeta * mass * w)
        self._mass = mass

    @property
    def mass_kg(self) -> Any:
        """Mass the gains are normalised by, kg."""
        return float(self._mass[0]) if self._single else self._mass


class DamperCoupling(_Coupling):
    """Pure damper ``f_h = B (v_o - v_h)``.

    Parameters
    ----------
    configs : DamperCouplingConfig or sequence of them
        Stage parameters, one per trial of the batch.
    """

    def __init__(self, configs: Any) -> None:
        configs, single = as_batch(configs)
        super().__init__(configs, single, [0.0] * len(configs), [c.damping for c in configs])


class SpringDamperCoupling(_Coupling):
    """Spring and damper ``f_h = K (x_o - x_h) + B (v_o - v_h)`` with absolute gains.

    Parameters
    ----------
    configs : SpringDamperCouplingConfig or sequence of them
        Stage parameters, one per trial of the batch.
    """

    def __init__(self, configs: Any) -> None:
        configs, single = as_batch(configs)
        super().__init__(configs, single, [c.stiffness for c in configs],
                         [c.damping for c in configs])


