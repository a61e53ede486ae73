"""The package's import graph, read from the source with ``ast`` (no import runs): no cycle, the
rooms layered top-down as the README's layout lists them, and imports inside functions only
where they keep the importing module light.

Every import counts, those inside functions and under ``TYPE_CHECKING`` too: a cycle hidden in a
function is still a cycle in the design. The one way up the layers is a registry, the seam the
rooms and the plug-ins enter through: a registry lists its built-in records from the rooms above
it, and a module looks a record up in a registry above it, both inside a function.
"""

from __future__ import annotations

import ast
import functools
import re
import sys
from pathlib import Path

import pytest

from tests.helpers import REPO

pytestmark = pytest.mark.xdist_group("import_graph")  # one worker parses the package, once

PACKAGE = REPO / "study"

ROOMS = ("cli", "fidelity", "studies", "reports", "run", "protocol", "tasks", "participants", "people_logs",
         "control", "environments", "devices", "stability", "stats", "recording", "base")
"""The rooms, top to bottom: a module may import from its own room and the rooms below it."""

BASE = ("errors", "quantities", "kernels", "lazy", "plugins", "contract_check", "files",
        "parallel", "param_paths")
"""The top-level modules every room may use (the room ``base``)."""


def _library(name: str) -> bool:
    """Whether top-level package ``name`` is a library outside Python's own (numpy, pydantic,
    Pinocchio, ...): what an import inside a function may put off, so that ``study --help`` and
    the light commands do not pay for it."""
    return name not in sys.stdlib_module_names and name not in ("__future__", "study")


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


@functools.lru_cache(maxsize=None)
def _tree(path: Path) -> ast.Module:
    """The module's syntax tree (parsed once for all the tests of this module: read only)."""
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def _imports(name: str, path: Path, known: set[str]) -> list[tuple[str, int, bool]]:
    """(module imported, line, whether inside a function) of every import of ``study`` in the
    module, resolved to the deepest module that exists."""
    tree = _tree(path)
    local: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            local.update(id(sub) for sub in ast.walk(node) if sub is not node)
    base = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                up = base.split(".")
                up = up[:len(up) - (node.level - 1)] if node.level > 1 else up
                module = ".".join(up + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            targets = [f"{module}.{a.name}" for a in node.names] or [module]
        else:
            continue
        for target in targets:
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target and target != name and target != "study":
                out.append((target, node.lineno, id(node) in local))
    return out


def _room(module: str) -> str:
    parts = module.split(".")
    return "base" if len(parts) == 2 and parts[1] in BASE else parts[1]


@functools.lru_cache(maxsize=None)
def _graph() -> dict[str, list[tuple[str, int, bool]]]:
    modules = _modules()
    known = set(modules)
    return {name: _imports(name, path, known) for name, path in modules.items()}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected sets of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            members = []
            while True:
                w = stack.pop()
                on.discard(w)
                members.append(w)
                if w == v:
                    break
            if len(members) > 1:
                found.append(sorted(members))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycle():
    """Package faces (an ``__init__`` re-exporting its modules) are left out: importing a module
    of a package runs its face, which is no dependency of the module's own."""
    modules = _modules()
    faces = {name for name, path in modules.items() if path.name == "__init__.py"}
    graph = {name: {t for t, _, _ in imports if t not in faces}
             for name, imports in _graph().items()}
    assert _cycles(graph) == []


def test_a_cycle_is_found():
    """The cycle finder finds what it is there to find."""
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_every_room_is_placed():
    rooms = {p.name for p in PACKAGE.iterdir()
             if p.is_dir() and any(p.rglob("*.py"))} | {"base"}
    loose = {p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__"}
    assert rooms == set(ROOMS), "place a new room in ROOMS"
    assert loose == set(BASE), "a top-level module is base; anything else belongs in a room"


def test_no_import_runs_up_the_layers_but_to_and_from_registries():
    upward = []
    for name, imports in _graph().items():
        for target, line, local in imports:
            a, b = _room(name), _room(target)
            if ROOMS.index(b) >= ROOMS.index(a):
                continue
            through_registry = local and (target.endswith(".registry")
                                          or name.endswith(".registry"))
            if not through_registry:
                upward.append(f"{name}:{line} ({a}) imports {target} ({b})")
    assert upward == []


def test_the_readme_layout_lists_the_rooms_in_order():
    text = (REPO / "README.md").read_text(encoding="utf-8")
    block = text[text.index("### Layout"):]
    block = block[block.index("```\nstudy/\n"):]
    block = block[:block.index("\n```", 4)]
    listed = re.findall(r"^  ([a-z_]+)/ ", block, flags=re.M)
    assert listed == [r for r in ROOMS if r != "base"]
    base = block[block.index("(base)"):]
    assert sorted(re.findall(r"([a-z_]+)\.py", base)) == sorted(BASE)


def _top_level_imports() -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    """Per module: the modules of ours and the other top-level packages it imports when it is
    imported (outside functions and ``TYPE_CHECKING``)."""
    modules = _modules()
    known = set(modules)
    ours: dict[str, set[str]] = {}
    theirs: dict[str, set[str]] = {}
    for name, path in modules.items():
        tree = _tree(path)
        skip: set[int] = set()
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) or (
                    isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)):
                skip.update(id(sub) for sub in ast.walk(node) if sub is not node)
        ours[name], theirs[name] = set(), set()
        for node in ast.walk(tree):
            if id(node) in skip or not isinstance(node, (ast.Import, ast.ImportFrom)):
                continue
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                targets = [f"{node.module}.{a.name}" for a in node.names] + [node.module or ""]
            for target in targets:
                if target.split(".")[0] != "study":
                    theirs[name].add(target.split(".")[0])
                    continue
                while target and target not in known:
                    target = target.rpartition(".")[0]
                if target and target not in ("study", name):
                    ours[name].add(target)
    return ours, theirs


def test_imports_inside_functions_keep_the_importer_light():
    """An import of ours inside a function either loads a library (:func:`_library`) that the
    importing module does not load when it is imported (what keeps ``study --help``,
    ``study validate`` and the other light commands light), or looks a record up in a registry
    (the one way up the layers). Any other belongs at the top of the module."""
    ours, theirs = _top_level_imports()
    modules = set(ours)

    def packages(name: str) -> list[str]:
        parts = name.split(".")
        return [".".join(parts[:i]) for i in range(2, len(parts)) if ".".join(parts[:i]) in modules]

    memo: dict[str, frozenset[str]] = {}

    def heavy(name: str) -> frozenset[str]:
        # Importing a module runs its packages' __init__ too, and a package may import its own
        # modules: a cycle once packages count. So walk everything the import reaches, the same
        # set whatever order the walk takes (a guarded recursion's answer hung on set order).
        if name not in memo:
            reached, todo = set(), [name]
            while todo:
                module = todo.pop()
                if module not in reached:
                    reached.add(module)
                    todo.extend(ours[module] | set(packages(module)))
            memo[name] = frozenset(
                library for module in reached for library in theirs[module] if _library(library)
            )
        return memo[name]

    needless = []
    for name, imports in _graph().items():
        for target, line, local in imports:
            if not local or name.endswith(".registry") or target.endswith(".registry"):
                continue
            gained = heavy(target).union(*(heavy(p) for p in packages(target))) - heavy(name)
            if not gained:
                needless.append(f"{name}:{line} imports {target} inside a function")
    assert sorted(set(needless)) == []
