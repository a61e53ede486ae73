"""Parameters of 002's switched virtual environments for a 1-DOF task (light: pydantic only)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from study.quantities import KeyProblem, NonNegative, Positive, Real

__all__ = ["Environment002Config", "SwitchedEnvironmentConfig", "SWITCHED_STATE_FIELDS",
           "SWITCHED_MEASURES"]

SWITCHED_STATE_FIELDS: tuple[tuple[str, str], ...] = (
    ("environment_regime_1", "Active environment: 0 for A, 1 for B"),
    ("environment_spring_force_n", "State x2 of the environment: its spring's force, N"),
    ("environment_velocity_m_s", "State x3 of the environment: its mass's velocity, m/s"),
)
"""What a switched environment records per sample after the task's fields."""
SWITCHED_MEASURES: tuple[str, ...] = ("switches", "missed_switches", "max_switch_delay_s")
"""What it reports per trial: switches carried out, requests never carried out (dropped by
``skip`` or pending at the end) and the longest wait of a switch for the guard, s."""


class Environment002Config(BaseModel):
    """One of 002's environments (its Fig. 3): a spring ``K`` in series with a damper ``B2``
    driving a mass ``M`` with damping ``B3``, and a feed-through damper ``B1``."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    M: Positive = Field(description="Mass, kg.")
    K: Positive = Field(description="Spring, N/m.")
    B1: Real = Field(description="Feed-through damper, N s/m (002: negative).")
    B2: Positive = Field(description="Damper in series with the spring, N s/m.")
    B3: NonNegative = Field(description="Damping of the mass, N s/m.")


class SwitchedEnvironmentConfig(BaseModel):
    """002's environments A and B behind a surface at ``position``: the handle engages them when
    its measured position passes the surface (pushing into a virtual object whose dynamics
    switch), through 002's damper coupling ``b*``; the switch follows 002's state-dependent rule
    or the user's requests, with or without the hybrid-passivity guard."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    type: Literal["switched_environment"] = Field(description="Environment kind.")
    position: Real = Field(0.0, description="Surface where the handle engages the environment, m.")
    a: Environment002Config = Field(
        Environment002Config(M=0.02, K=20.0, B1=-0.11, B2=20.0, B3=0.01),
        description="Environment A (002, Sect. 3.1).")
    b: Environment002Config = Field(
        Environment002Config(M=0.05, K=50.0, B1=-0.11, B2=100.0, B3=0.05),
        description="Environment B (002, Sect. 3.2).")
    coupling_damping: Positive = Field(12.0, description="Damper coupling b*, N s/m (002).")
    guard: Literal["none", "passive_hybrid"] = Field(
        "none", description="none: switch when asked; passive_hybrid: only once 002's Eq. 10 "
                            "holds (the environment's energy in the regime switched into is at "
                            "most what it was at that regime's last activation plus the "
                            "handle's work on it since: the port reading of the storage, which "
                            "002 does not name).")
    policy: Literal["queue", "skip"] = Field(
        "skip", description="A request arriving while one is pending: queue waits behind it; "
                            "skip drops the pending one (counted as missed).")
    request_period_s: Positive | None = Field(
        None, le=600.0, description="null: 002's state-dependent rule (A when x2 x3 >= 0, "
                                    "else B); a period: the user asks for the other "
                                    "environment every that many seconds, s.")

    def check_rate(self, rate_hz: float) -> None:
        """Refuse requests faster than the controller samples (a task's parameters call it).

        Raises
        ------
        study.quantities.KeyProblem
            On ``request_period_s``.
        """
        if self.request_period_s is not None and self.request_period_s * rate_hz < 1.0:
            raise KeyProblem("request_period_s", f"{self.request_period_s:g} s is shorter than "
                                                 f"the controller's period {1.0 / rate_hz:g} s")

    @model_validator(mode="after")
    def _loop_solvable(self) -> SwitchedEnvironmentConfig:
        for name in ("a", "b"):
            if not 1.0 + getattr(self, name).B1 / self.coupling_damping > 0.0:
                raise KeyProblem(f"{name}.B1", f"{getattr(self, name).B1} N s/m: the coupled "
                                               f"velocity needs B1 > -coupling_damping "
                                               f"({-self.coupling_damping} N s/m)")
        return self
