"""Dotted paths into the tree of trial parameters.

A factor level, a ``--set`` override and a protocol default all name a parameter the same way:
``environment.stiffness``, ``controller.rate_hz``, ``device.mass`` or, for sequences,
``controller.chain[0].mu[1]``. This module parses such paths and reads or replaces the value
they name in a nested tree of dicts and lists.
"""

from __future__ import annotations

import copy
import re
from typing import Any

__all__ = ["parse_path", "get_path", "set_path", "with_values", "as_tree"]

_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")


def parse_path(path: str) -> tuple[str | int, ...]:
    """Split ``a.b[0].c`` into ``("a", "b", 0, "c")``.

    Raises
    ------
    ValueError
        If the text is not a dotted path of identifiers with optional ``[index]`` suffixes.
    """
    if not isinstance(path, str) or not path:
        raise ValueError("a dotted path such as environment.stiffness is expected")
    parts: list[str | int] = []
    for piece in path.split("."):
        m = _PART.fullmatch(piece)
        if m is None:
            raise ValueError(f"{path!r} is not a dotted path (identifiers joined by '.', "
                             "optional [index] after a name)")
        parts.append(m.group(1))
        parts.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return tuple(parts)


def get_path(tree: Any, parts: tuple[str | int, ...]) -> Any:
    """Value at ``parts`` in ``tree``.

    Raises
    ------
    KeyError
        Naming the first part that does not exist, and what exists there.
    """
    node = tree
    for i, part in enumerate(parts):
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                size = len(node) if isinstance(node, list) else "no"
                raise KeyError(f"index [{part}] does not exist ({size} items there)")
            node = node[part]
        else:
            if not isinstance(node, dict) or part not in node:
                keys = ", ".join(sorted(node)) if isinstance(node, dict) else "not a mapping"
                raise KeyError(f"{part!r} does not exist (there: {keys})")
            node = node[part]
    return node


def set_path(tree: Any, parts: tuple[str | int, ...], value: Any) -> None:
    """Replace the existing value at ``parts`` in place (the path must exist)."""
    parent = get_path(tree, parts[:-1])
    get_path(parent, parts[-1:])
    parent[parts[-1]] = value


def with_values(tree: dict[str, Any], values: list[tuple[tuple[str | int, ...], Any]]) -> dict[str, Any]:
    """A deep copy of ``tree`` with each ``(parts, value)`` applied in order."""
    out = copy.deepcopy(tree)
    for parts, value in values:
        set_path(out, parts, copy.deepcopy(value))
    return out


def as_tree(value: Any) -> Any:
    """``value`` with every tuple turned into a list, recursively: the tree a path indexes and
    a factor level replaces in (a model's dump holds its sequences as tuples)."""
    if isinstance(value, dict):
        return {k: as_tree(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [as_tree(v) for v in value]
    return value
