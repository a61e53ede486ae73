"""The virtual guide that holds the handle in the plane of the pick-and-place transfer."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["HandleGuide"]

class HandleGuide:
    """A virtual guide on the handle: a spring and damper along ``normal`` about the plane
    ``normal . x = offset``, on the measured handle state,
    ``f = -(K (normal . x_h - offset) + B normal . v_h) normal``.

    A task whose motion lies in a plane holds the handle in it with this (the friction task's
    scene is a vertical plane; 004's participants kept their motion in it themselves).

    Parameters
    ----------
    normal : array_like
        Unit normal of the plane, world axes (3 values).
    offset : float
        Position of the plane along ``normal``, m.
    stiffness : float
        Guide stiffness K, N/m.
    damping : float
        Guide damping B, N s/m.
    """

    def __init__(self, normal: Any, offset: float, stiffness: float, damping: float) -> None:
        self.normal = np.asarray(normal, dtype=float).reshape(3)
        self.offset = float(offset)
        self.stiffness = float(stiffness)
        self.damping = float(damping)
        self.terms = np.concatenate((-self.stiffness * self.normal, -self.damping * self.normal,
                                     [-self.stiffness * self.offset], self.normal))
        """``-K n, -B n, -K offset, n`` (10 values): the guide as the chain's command kernel
        evaluates it."""


