"""The sampled controller of a 1-DOF device: its rate and its velocity estimate."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["ControllerConfig"]


class ControllerConfig(BaseModel):
    """Controller parameters (SI units)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    rate_hz: float = Field(1000.0, gt=0, le=100_000, description="Controller sampling rate, Hz.")
    velocity_filter_hz: float = Field(
        100.0, gt=0, description="Cut-off of the low-pass on differentiated encoder position, Hz.")

    @property
    def period_s(self) -> float:
        """Sampling period T, s."""
        return 1.0 / self.rate_hz

    @property
    def period_ns(self) -> int:
        """Sampling period in whole nanoseconds (the recording's time base)."""
        return round(1e9 / self.rate_hz)
