"""What the contract checkers share: their error, and how they compare two runs."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from study.errors import StudyError
from study.plugins import resolve

__all__ = ["ContractError", "fail", "resolved", "same"]


class ContractError(StudyError, TypeError):
    """A plug-in does not keep its contract; the message lists every problem."""


def fail(what: str, problems: list[str]) -> None:
    """Raise :class:`ContractError` for ``what`` listing ``problems``, if there are any."""
    if problems:
        raise ContractError(f"{what}:\n" + "\n".join(f"- {p}" for p in problems))


def resolved(reference: Any, problems: list[str]) -> Any:
    """The object of import string ``reference`` (:func:`study.plugins.resolve`), or None with
    the reason appended to ``problems``."""
    try:
        return resolve(reference)
    except StudyError as exc:
        problems.append(str(exc))
        return None


def same(a: Any, b: Any) -> bool:
    """Equal, NaN equal to NaN, arrays element by element."""
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b
