"""Strict YAML reading: line numbers, duplicate keys, tags and aliases."""

from __future__ import annotations

import pytest

from study.errors import ProtocolError
from study.protocol.yaml_source import dotted, load_yaml


def test_values_and_lines():
    data, src = load_yaml("a: 1\nb:\n  c: [x, 2.5]\n  d: null\n", "f.yaml")
    assert data == {"a": 1, "b": {"c": ["x", 2.5], "d": None}}
    assert src.lines["a"] == 1 and src.lines["b.c"] == 3 and src.lines["b.d"] == 4
    assert src.line_of("b.c[1]") == 3
    assert src.line_of("b.zzz") == 2  # falls back to the enclosing key


def test_duplicate_key_names_both_lines():
    with pytest.raises(ProtocolError) as e:
        load_yaml("a: 1\nb: 2\na: 3\n", "f.yaml")
    assert str(e.value) == "f.yaml:3: a: duplicate key 'a' (first defined on line 1)"


def test_nested_duplicate_key():
    with pytest.raises(ProtocolError, match=r"f.yaml:3: x.y: duplicate key"):
        load_yaml("x:\n  y: 1\n  y: 2\n", "f.yaml")


@pytest.mark.parametrize("text", [
    "a: !!python/object/apply:os.system ['echo hi']\n",
    "a: !!python/name:os.system\n",
    "a: !custom 3\n",
    "a: !!set {x, y}\n",
    "a: !!binary aGVsbG8=\n",
])
def test_object_constructing_tags_are_errors(text):
    with pytest.raises(ProtocolError, match=r"f.yaml:1: a: tag .* is not allowed"):
        load_yaml(text, "f.yaml")


def test_aliases_and_merge_keys_are_errors():
    with pytest.raises(ProtocolError, match="aliases"):
        load_yaml("a: &x {k: 1}\nb: *x\n", "f.yaml")
    with pytest.raises(ProtocolError, match="merge keys"):
        load_yaml("a: {k: 1}\nb:\n  <<: {k: 2}\n", "f.yaml")


def test_syntax_error_has_line():
    with pytest.raises(ProtocolError, match=r"f.yaml:2: not valid YAML"):
        load_yaml("a: [1, 2\nb: 3\n", "f.yaml")


def test_empty_file():
    with pytest.raises(ProtocolError, match="empty"):
        load_yaml("# nothing\n", "f.yaml")


def test_dotted():
    assert dotted(("a", "b", 0, "c", 2)) == "a.b[0].c[2]"
    assert dotted(()) == ""


def test_libyaml_and_the_pure_python_parser_read_every_shipped_file_alike(monkeypatch):
    """The faster libyaml parser (yaml_source.SafeLoader) and PyYAML's own give the same data and
    the same line of every key, for every shipped protocol and device sidecar, and the same
    strings for quoted exponents."""
    import yaml

    from study.protocol import yaml_source
    from tests.helpers import REPO

    assert yaml_source.SafeLoader is yaml.CSafeLoader  # the wheels are built with libyaml
    files = sorted((REPO / "protocols").glob("*.yaml")) + sorted(
        (REPO / "device_models").glob("*.yaml"))
    texts = [f.read_text() for f in files] + ['a: 1e3\nb: "1e3"\nc: |\n  1e3\n']
    fast = [load_yaml(text, "f.yaml") for text in texts]
    monkeypatch.setattr(yaml_source, "SafeLoader", yaml.SafeLoader)
    slow = [load_yaml(text, "f.yaml") for text in texts]
    for (data, lines), (data_py, lines_py) in zip(fast, slow):
        assert data == data_py and lines.lines == lines_py.lines
    assert fast[-1][0] == {"a": 1000.0, "b": "1e3", "c": "1e3\n"}
    assert len(files) > 10
