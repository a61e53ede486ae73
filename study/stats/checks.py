"""The arguments every analysis shares, checked once: the significance level and the
sphericity correction."""

from __future__ import annotations

import math
from typing import Any

from study.errors import DataError

__all__ = ["ADJUSTMENTS", "CORRECTIONS", "CORRECTION_NAMES", "check_alpha", "check_correction"]

CORRECTIONS: tuple[str, ...] = ("none", "gg", "hf")
"""Sphericity corrections of p-values: none, Greenhouse-Geisser, Huynh-Feldt."""

ADJUSTMENTS: tuple[str, ...] = ("holm", "bonferroni", "none")
"""Multiple-comparison adjustments of post-hoc p-values: Holm, Bonferroni, none."""

CORRECTION_NAMES: dict[str, str] = {"none": "uncorrected", "gg": "Greenhouse-Geisser",
                                    "hf": "Huynh-Feldt"}
"""Each correction's name in words."""


def check_alpha(alpha: Any) -> float:
    """``alpha`` as a float strictly between 0 and 1.

    Raises
    ------
    DataError
        (a ValueError) for anything else, booleans included.
    """
    if isinstance(alpha, bool):
        raise DataError(f"alpha must be a number, got {alpha!r}")
    try:
        value = float(alpha)
    except (TypeError, ValueError):
        raise DataError(f"alpha must be a number, got {alpha!r}") from None
    if not math.isfinite(value):
        raise DataError(f"alpha must be finite, got {alpha!r}")
    if not 0 < value < 1:
        raise DataError(f"alpha must lie strictly between 0 and 1, got {value:g}")
    return value


def check_correction(correction: Any) -> str:
    """``correction`` as one of :data:`CORRECTIONS` (any case).

    Raises
    ------
    DataError
        (a ValueError) for anything else.
    """
    if not isinstance(correction, str) or correction.lower() not in CORRECTIONS:
        raise DataError(
            f"correction must be one of {', '.join(map(repr, CORRECTIONS))}, got {correction!r}"
        )
    return correction.lower()
