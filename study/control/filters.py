"""Filter stages: the first-order low-pass on the command."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from study.control.batching import BatchedStage, as_batch, trial_vectors
from study.control.contract import StageContext
from study.control.tick import Tick
from study.kernels import kernel

__all__ = ["LowPass"]

@kernel
def _low_pass(u, y, a):
    """One tick of first-order low-passes: ``y = a y + (1 - a) u = a (y - u) + u``, written into
    ``y`` and ``u``."""
    for i in range(u.shape[0]):
        for c in range(u.shape[1]):
            value = (y[i, c] - u[i, c]) * a[i] + u[i, c]
            y[i, c] = value
            u[i, c] = value


class LowPass(BatchedStage):
    """First-order low-pass with exact discretisation, ``a = exp(-2 pi f_c T)``.

    ``y(n) = a y(n-1) + (1 - a) u(n)``: the continuous filter ``1 / (1 + s / (2 pi f_c))``
    sampled with the input held over the period that ends at the sample, so a unit step applied
    at tick 0 gives ``y(n) = 1 - exp(-(n + 1) T / tau)``, ``tau = 1 / (2 pi f_c)``. In a chain it
    filters the joint torques and the port force accumulated so far (each with its own state:
    the port force stays Cartesian, and the passivity observer books what is delivered). The
    state starts at zero.

    Parameters
    ----------
    configs : LowPassConfig or sequence of them
        Stage parameters, one per trial of the batch.
    period_s : float
        Controller period T, s.
    size : int
        Number of filtered channels.
    """

    @classmethod
    def build(cls, configs: Any, context: StageContext) -> LowPass:
        """The stage of a chain (:class:`~study.control.contract.StageSpec`)."""
        return cls(configs, context.period_s, context.channels)

    def __init__(self, configs: Any, period_s: float, size: int) -> None:
        configs, self._single = as_batch(configs)
        self.config = configs[0]
        self._a = np.exp(-2.0 * math.pi * np.array([c.cutoff_hz for c in configs], dtype=float)
                         * period_s)
        self._y = np.zeros((len(configs), size))

    @property
    def a(self) -> Any:
        """Pole of the discrete filter (one per trial in a batch)."""
        return float(self._a[0]) if self._single else self._a

    @property
    def state(self) -> np.ndarray:
        """Filter output of the last tick."""
        return self._view(self._y).copy()

    def reset(self) -> None:
        """Set the filter state to zero."""
        self._y.fill(0.0)

    def filter(self, u: Any) -> np.ndarray:
        """Advance one tick with input ``u`` (all channels) and return the output."""
        values = trial_vectors(u, self._y.shape[1]).copy()
        _low_pass(values, self._y, self._a)
        return self._view(values)

    def apply(self, w: Tick) -> None:
        """Filter the joint torques and the port force accumulated so far, in place (the
        channels are the joints, then the port force's three axes)."""
        _low_pass(w.command, self._y, self._a)

