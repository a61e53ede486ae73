"""The published values of the friction study (004, Tables 2 and 3), read from
``published.json`` beside this module: stored once, as data, with their source."""

from __future__ import annotations

import json
from functools import lru_cache
from importlib import resources
from typing import Any

__all__ = ["published"]


@lru_cache(maxsize=None)
def published() -> dict[str, Any]:
    """The contents of ``published.json`` (source, Table 2, Table 3)."""
    text = (resources.files(__package__) / "published.json").read_text(encoding="utf-8")
    return json.loads(text)
