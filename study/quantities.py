"""Number types of the parameter models: finite, strict, and in the range the physics allows.

Every number a protocol, a device model or a ``--set`` writes is validated by one of these types
(light: pydantic only). They are *strict*: ``true`` is not a stiffness and ``"3"`` is not a count
(pydantic's default would read them as 1.0 and 3), while a whole number is a valid real (YAML's
``1000`` for ``1000.0``). They are *finite*: ``.inf`` and ``.nan`` are refused. The ranges appear
in the protocol schema (``study protocol schema``) as ``minimum``/``exclusiveMinimum``/``maximum``.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

__all__ = ["KeyProblem", "Real", "NonNegative", "Positive", "Fraction", "Count", "Flag", "Duration",
           "TimeLimit", "MAX_TRIAL_S", "MAX_SAMPLES_PER_TRIAL"]

class KeyProblem(ValueError):
    """What a parameter model's validator raises about one key of the parameters it checks, so
    that the error points at that key's line (pydantic alone would point at the model).

    Parameters
    ----------
    key : str
        Dotted path of the key, relative to the model that raises (``task.start``).
    message : str
        What is wrong and what is allowed (without the key).
    """

    def __init__(self, key: str, message: str) -> None:
        self.key = key
        self.message = message
        super().__init__(f"{key}: {message}")


MAX_TRIAL_S = 600.0
"""Longest trial, s: ten minutes, far beyond any trial of a haptics user study (seconds), and a
bound on the work and memory of one trial."""

MAX_SAMPLES_PER_TRIAL = 1_000_000
"""Most controller ticks in one trial (``time_limit_s x rate_hz``): 1000 s at 1 kHz, 100 s at
10 kHz. A trial's signals are held in memory until it is recorded: about 200 MB at this bound."""

Real = Annotated[float, Field(strict=True, allow_inf_nan=False)]
"""A finite real number (an integer is accepted, a boolean or a string is not)."""

NonNegative = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0)]
"""A finite real number >= 0 (damping, stiffness, friction coefficients, gains)."""

Positive = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0)]
"""A finite real number > 0 (masses, lengths, rates, cut-off frequencies)."""

Fraction = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0, le=1)]
"""A finite real number in [0, 1]."""

Duration = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0, le=MAX_TRIAL_S)]
"""A phase of a trial, s: from 0 to :data:`MAX_TRIAL_S`."""

TimeLimit = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=MAX_TRIAL_S)]
"""The longest a trial may last, s: above 0, at most :data:`MAX_TRIAL_S`."""

Count = Annotated[int, Field(strict=True, ge=1)]
"""A whole number >= 1 (``true`` and ``2.0`` are refused)."""

Flag = Annotated[bool, Field(strict=True)]
"""``true`` or ``false`` only (not ``1``, ``"yes"`` or ``"false"``)."""
