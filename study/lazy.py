"""Lazy exports for a subpackage's ``__init__``: a name is imported when it is first used.

A subpackage such as :mod:`study.devices` exports both light names (configurations, which a
protocol loader needs) and heavy ones (Pinocchio devices). Importing the package must not load
the physics stack, so its ``__init__`` maps each exported name to the module that defines it and
imports that module on first access (PEP 562).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(package: str, names: Mapping[str, str]) -> tuple[Callable[[str], Any],
                                                                  Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for ``package``, resolving ``names`` lazily.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    names : mapping of str to str
        Exported name -> module (absolute, or relative to ``package`` with a leading dot).
    """

    def __getattr__(name: str) -> Any:
        try:
            module = names[name]
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        return getattr(importlib.import_module(module, package), name)

    def __dir__() -> list[str]:
        return sorted(names)

    return __getattr__, __dir__
