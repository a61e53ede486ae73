"""Strict YAML reading with the line number of every key.

Protocols are hand-edited, so every later error must point at a line. This module composes the
YAML node graph itself (safe scalars only), rejects what a condition table never needs (duplicate
keys, tags that construct objects, anchors merged into mappings) and returns plain Python data
together with a map from dotted path to line.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

import yaml

from study.errors import ProtocolError

__all__ = ["SourceMap", "load_yaml", "dotted", "plain_number", "SafeLoader", "safe_load"]

SafeLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
"""PyYAML's safe loader on libyaml's parser where PyYAML was built with it (the wheels are), its
pure-Python one otherwise: the same documents give the same nodes and data, ten times faster (a
device sidecar with its comments took 11 ms to read in pure Python). libyaml refuses documents
nested more than 1000 levels deep."""


def safe_load(text: str) -> Any:
    """``yaml.safe_load`` with :data:`SafeLoader`."""
    return yaml.load(text, Loader=SafeLoader)

_EXPONENT_FLOAT = re.compile(r"[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+")


def plain_number(value: Any) -> Any:
    """``value``, or the float it spells when it is a string such as ``1e-3`` or ``2E6``.

    YAML 1.1 (PyYAML's) reads an exponent without a dot as a string, while YAML 1.2 and every
    reader of a protocol take it as a number; the parameter models are strict (no strings for
    numbers), so an unquoted ``1e-3`` is made the number it looks like.
    """
    if isinstance(value, str) and _EXPONENT_FLOAT.fullmatch(value):
        return float(value)
    return value

_SCALAR_TAGS = {
    "tag:yaml.org,2002:str",
    "tag:yaml.org,2002:int",
    "tag:yaml.org,2002:float",
    "tag:yaml.org,2002:bool",
    "tag:yaml.org,2002:null",
}
_MAP_TAG = "tag:yaml.org,2002:map"
_SEQ_TAG = "tag:yaml.org,2002:seq"


def dotted(path: tuple[str | int, ...]) -> str:
    """Render a key path as ``a.b[0].c``.

    Parameters
    ----------
    path : tuple of str or int
        Mapping keys (str) and sequence indices (int), outermost first.
    """
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


@dataclass(frozen=True)
class SourceMap:
    """Where each key of a YAML document stands.

    Attributes
    ----------
    file : str
        The file name, as given by the user.
    lines : dict
        Dotted path -> 1-based line of the key (or of the item, for sequence items).
    """

    file: str
    lines: dict[str, int] = field(default_factory=dict)

    def line_of(self, path: str) -> int | None:
        """Line of ``path`` or of its nearest enclosing key that has one."""
        while True:
            if path in self.lines:
                return self.lines[path]
            if not path:
                return None
            cut = max(path.rfind("."), path.rfind("["))
            path = path[:cut] if cut > 0 else ""

    def error(self, path: str, message: str) -> ProtocolError:
        """A :class:`ProtocolError` located at ``path``."""
        return ProtocolError(message, file=self.file, line=self.line_of(path) or 1, path=path)


def load_yaml(text: str, file: str) -> tuple[Any, SourceMap]:
    """Parse one YAML document strictly.

    Parameters
    ----------
    text : str
        The document.
    file : str
        Name used in error messages.

    Returns
    -------
    data : object
        Plain dicts, lists, str, int, float, bool and None.
    source : SourceMap
        Line of every key.

    Raises
    ------
    ProtocolError
        On syntax errors, duplicate keys, non-string keys, aliases and any tag other than the
        standard scalar, mapping and sequence tags.
    """
    source = SourceMap(file)
    try:
        node = yaml.compose(text, Loader=SafeLoader)
    except RecursionError:
        raise ProtocolError("the document is nested too deeply", file=file, line=1) from None
    except yaml.MarkedYAMLError as exc:
        if "maximum nesting depth" in str(exc.problem):  # libyaml's bound
            raise ProtocolError("the document is nested too deeply", file=file, line=1) from None
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else 1
        raise ProtocolError(f"not valid YAML: {exc.problem or exc}", file=file, line=line) from None
    except yaml.YAMLError as exc:  # pragma: no cover - composer errors are all marked
        raise ProtocolError(f"not valid YAML: {exc}", file=file, line=1) from None
    if node is None:
        raise ProtocolError("the file is empty (a mapping of protocol keys is expected)", file=file, line=1)
    constructor = yaml.SafeLoader("")
    seen: set[int] = set()

    def build(n: yaml.Node, path: tuple[str | int, ...]) -> Any:
        where = dotted(path)
        if id(n) in seen:
            raise source.error(where, "YAML aliases (*name) are not allowed; write the value out")
        seen.add(id(n))
        if isinstance(n, yaml.MappingNode):
            if n.tag != _MAP_TAG:
                raise source.error(where, f"tag {n.tag} is not allowed (plain mappings only)")
            out: dict[str, Any] = {}
            for key_node, value_node in n.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    raise source.error(where, "merge keys (<<) are not allowed; write the keys out")
                if not isinstance(key_node, yaml.ScalarNode) or key_node.tag not in _SCALAR_TAGS:
                    raise ProtocolError("keys must be plain scalars", file=file,
                                        line=key_node.start_mark.line + 1, path=where or None)
                key = str(key_node.value)
                sub = (*path, key)
                if key in out:
                    first = source.lines[dotted(sub)]
                    raise ProtocolError(f"duplicate key {key!r} (first defined on line {first})",
                                        file=file, line=key_node.start_mark.line + 1,
                                        path=dotted(sub))
                source.lines[dotted(sub)] = key_node.start_mark.line + 1
                out[key] = build(value_node, sub)
            return out
        if isinstance(n, yaml.SequenceNode):
            if n.tag != _SEQ_TAG:
                raise source.error(where, f"tag {n.tag} is not allowed (plain sequences only)")
            items = []
            for i, item in enumerate(n.value):
                source.lines[dotted((*path, i))] = item.start_mark.line + 1
                items.append(build(item, (*path, i)))
            return items
        if n.tag not in _SCALAR_TAGS:
            raise ProtocolError(
                f"tag {n.tag} is not allowed (only plain strings, numbers, booleans and null)",
                file=file, line=n.start_mark.line + 1, path=where or None)
        value = constructor.construct_object(n)
        if not n.style:  # unquoted (None; libyaml: ""): 1e-3 is a number; "1e-3" stays a string
            value = plain_number(value)
        if isinstance(value, float) and not math.isfinite(value):
            raise ProtocolError(f"{n.value} is not a finite number (a protocol's numbers are "
                                "finite: write a bound, or null where a parameter allows none)",
                                file=file, line=n.start_mark.line + 1, path=where or None)
        return value

    source.lines[""] = node.start_mark.line + 1
    try:
        return build(node, ()), source
    except RecursionError:
        raise ProtocolError("the document is nested too deeply", file=file, line=1) from None
