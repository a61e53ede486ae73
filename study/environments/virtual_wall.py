"""A virtual wall rendered through an optional virtual coupling.

The wall is the classic impedance-rendered surface of ``000_4f727094d1af32f1.txt`` (Eq. 1): a
penetration ``d`` and a penetration speed give the reaction force ``-(K d + B d')``, pushing only.
Its geometry is a pymunk shape, so the penetration is pymunk's signed distance from the rendered
point to the wall surface.

With a virtual coupling (Colgate, Stanley and Brown 1995; Adams and Hannaford 1999) the wall acts
on a massless proxy instead of the handle, and a spring ``K_c`` with a damper ``B_c`` in parallel
joins the proxy to the handle. Force balance on the massless proxy in contact,
``K_c (x - x_p) + B_c (x' - x_p') = K d_p + B d_p'``, is a first-order equation for the proxy that
is solved exactly over each sample with the measured handle position and velocity held. A coupling
with ``K_c = 0`` is a pure damper: the wall then relaxes under a steady push.
"""

from __future__ import annotations

import math

import pymunk

from study.environments.virtual_wall_config import VirtualWallConfig

__all__ = ["VirtualWall"]

_WALL_DEPTH_M = 1.0  # the wall is a thick box; handle travel never reaches its far side
_WALL_HALF_HEIGHT_M = 0.5


class VirtualWall:
    """Wall scene stepped at the controller rate.

    Parameters
    ----------
    config : VirtualWallConfig
        Wall and coupling parameters.
    period_s : float
        Controller period T, s.
    """

    def __init__(self, config: VirtualWallConfig, period_s: float) -> None:
        self.config = config
        self.period_s = period_s
        self.space = pymunk.Space()
        x0 = config.position
        self.wall_shape = pymunk.Poly(
            self.space.static_body,
            [(x0, -_WALL_HALF_HEIGHT_M), (x0 + _WALL_DEPTH_M, -_WALL_HALF_HEIGHT_M),
             (x0 + _WALL_DEPTH_M, _WALL_HALF_HEIGHT_M), (x0, _WALL_HALF_HEIGHT_M)])
        self.space.add(self.wall_shape)
        self.proxy_m = 0.0
        self.proxy_velocity_m_s = 0.0

    def reset(self, handle_position_m: float) -> None:
        """Place the proxy on the handle."""
        self.proxy_m = handle_position_m
        self.proxy_velocity_m_s = 0.0

    def sample_values(self) -> dict[str, float]:
        """No fields of its own: the wall's proxy is a task field."""
        return {}

    def measures(self) -> dict[str, float]:
        """No measures of its own."""
        return {}

    def penetration(self, position_m: float) -> float:
        """Depth of ``position_m`` inside the wall, m (0 outside)."""
        distance = self.wall_shape.point_query((position_m, 0.0)).distance
        return -distance if distance < 0.0 else 0.0

    def force(self, x_m: float, v_m_s: float) -> float:
        """Force to render on the handle for one controller sample.

        Parameters
        ----------
        x_m, v_m_s : float
            Measured handle position and estimated velocity.

        Returns
        -------
        float
            Commanded force on the handle, N (negative pushes out of the wall).
        """
        cfg = self.config
        coupling = cfg.coupling
        if coupling is None:
            depth = self.penetration(x_m)
            self.proxy_m, self.proxy_velocity_m_s = x_m - depth, 0.0 if depth > 0.0 else v_m_s
            if depth <= 0.0:
                return 0.0
            f = -(cfg.stiffness * depth + cfg.damping * v_m_s)
            return f if f < 0.0 else 0.0
        start = self.proxy_m
        inside = self.penetration(start) > 0.0
        end, velocity = self._advance_proxy(start, x_m, v_m_s, inside)
        if inside and self.penetration(end) <= 0.0:  # left the wall during the period
            end, velocity = self._advance_proxy(start, x_m, v_m_s, False)
        self.proxy_m, self.proxy_velocity_m_s = end, velocity
        return -(coupling.stiffness * (x_m - end) + coupling.damping * (v_m_s - velocity))

    def _advance_proxy(self, start_m: float, x_m: float, v_m_s: float,
                       contact: bool) -> tuple[float, float]:
        """Proxy position and velocity after one period with the handle held at ``x_m, v_m_s``.

        The massless proxy obeys ``b x_p' = drive - k x_p``: the coupling alone in free space,
        coupling and wall in parallel in contact. The velocity returned is the instantaneous one
        at the end of the period, so the coupling force equals the wall's force on the proxy
        (and is exactly zero in free space).
        """
        cfg = self.config
        kc, bc = cfg.coupling.stiffness, cfg.coupling.damping
        k, b, drive = kc, bc, bc * v_m_s + kc * x_m
        if contact:
            k, b, drive = k + cfg.stiffness, b + cfg.damping, drive + cfg.stiffness * cfg.position
        if b > 0.0 and k > 0.0:
            rest = drive / k
            end = rest + (start_m - rest) * math.exp(-k / b * self.period_s)
            return end, (drive - k * end) / b
        if b > 0.0:  # no spring: the proxy moves at the speed the dampers allow
            velocity = drive / b
            return start_m + velocity * self.period_s, velocity
        if k > 0.0:  # no damper: the springs balance at once
            end = drive / k
            return end, (end - start_m) / self.period_s
        return x_m, v_m_s  # no coupling element acts: the proxy sits on the handle
