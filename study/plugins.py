"""Plug-ins from other packages, through Python entry points.

A lab's package adds a task, a controller stage, a participant model or a report with no edit to
this package: it declares an entry point in one of the groups of :func:`groups` in its
``pyproject.toml``::

    [project.entry-points."study.tasks"]
    toy_reach = "toy_lab.task:TASK"

The object an entry point names is the registry's record (a ``TaskSpec``, ``StageSpec``,
``ParticipantSpec`` or ``ReportSpec``). Each registry reads its group once per process, after its
built-ins; a name that is already taken, an entry point that fails to import or names the wrong
kind of object is a :class:`~study.errors.PluginError` that names the distribution and the entry
point.
"""

from __future__ import annotations

from collections.abc import Iterable
from functools import cached_property
from importlib import metadata
from typing import Any, Callable, Generic, TypeVar

from study.errors import PluginError, UnknownRecord

__all__ = ["Registry", "groups", "load_group", "registries", "resolve"]

_REGISTRY_MODULE = "registry"
"""Every room's registries live in its module of this name (``study/<room>/registry.py``)."""

_T = TypeVar("_T")


def load_group(group: str, kind: type[_T], taken: dict[str, Any],
               name_of: Callable[[_T], str] = lambda spec: spec.name,
               check: Callable[[_T], list[str]] | None = None,
               origins: dict[str, str] | None = None) -> dict[str, _T]:
    """The records that installed distributions declare in entry-point ``group``.

    Parameters
    ----------
    group : str
        One of :func:`groups`.
    kind : type
        The record type each entry point must name.
    taken : dict
        Names registered already (the built-ins): a plug-in may not replace one.
    name_of : callable
        The registered name of a record.
    check : callable, optional
        The problems of a record as declared (a contract's declaration check); a record with
        any is refused.
    origins : dict, optional
        Filled with the distribution each record comes from, by name.

    Raises
    ------
    PluginError
        An entry point that fails to load, names no ``kind``, breaks its contract as declared,
        or takes a name twice.
    """
    found: dict[str, _T] = {}
    for entry in sorted(metadata.entry_points(group=group), key=lambda e: e.name):
        where = f"entry point {entry.name!r} ({entry.value}) of group {group!r}"
        dist = getattr(entry, "dist", None)
        if dist is not None:
            where += f" in distribution {dist.name!r}"
        try:
            record = entry.load()
        except (Exception, SystemExit) as exc:  # a broken plug-in must not read as our bug
            raise PluginError(f"{where} failed to load: {type(exc).__name__}: {exc}") from None
        if not isinstance(record, kind):
            raise PluginError(f"{where} names a {type(record).__name__}, not a {kind.__name__}")
        problems = check(record) if check is not None else []
        if problems:
            raise PluginError(f"{where} breaks its contract: {'; '.join(problems)}")
        name = name_of(record)
        if name in taken or name in found:
            raise PluginError(f"{where} registers {name!r}, which is taken already")
        found[name] = record
        if origins is not None:
            origins[name] = dist.name if dist is not None else "?"
    return found


def resolve(reference: str) -> Any:
    """The object of an import string ``"package.module:attribute"`` (imported now).

    Raises
    ------
    PluginError
        If the module or the attribute cannot be found.
    """
    import importlib

    module, _, attribute = reference.partition(":")
    if not module or not attribute:
        raise PluginError(f"{reference!r} is not an import string 'module:attribute'")
    try:
        target: Any = importlib.import_module(module)
    except (Exception, SystemExit) as exc:  # a plug-in's module that fails must not crash us
        raise PluginError(f"cannot import {module!r} (from {reference!r}): "
                          f"{type(exc).__name__}: {exc}") from None
    for part in attribute.split("."):
        try:
            target = getattr(target, part)
        except AttributeError:
            raise PluginError(f"{module!r} has no {attribute!r} (from {reference!r})") from None
    return target


class Registry(Generic[_T]):
    """The records of one plug-in point: the built-ins, then the entry points' (read once, on
    first use, so that importing a registry loads no plug-in).

    Parameters
    ----------
    group : str
        Entry-point group (``study.<kind>s``).
    kind : type
        The record type.
    builtins : callable
        Returns the built-in records (called on first use, so that their modules load late).
    what : str
        What a record is, for messages ("task", "stage", ...).
    key : callable
        The name a record is registered under.
    check : callable, optional
        The problems of a plug-in's record as declared (see :func:`load_group`).
    error : type
        What :meth:`get` raises for an unknown name: :class:`~study.errors.UnknownRecord` (a
        ``StudyError`` and a ``KeyError``) for every registry of the package.
    """

    def __init__(self, group: str, kind: type[_T], builtins: Callable[[], Iterable[_T]],
                 what: str, key: Callable[[_T], str] = lambda spec: spec.name,
                 check: Callable[[_T], list[str]] | None = None,
                 error: type[Exception] = UnknownRecord) -> None:
        self.group, self.kind, self.what = group, kind, what
        self._builtins, self._key, self._check, self._error = builtins, key, check, error

    @cached_property
    def _records(self) -> dict[str, _T]:
        records = {self._key(spec): spec for spec in self._builtins()}
        self._origins = {name: "study" for name in records}
        records.update(load_group(self.group, self.kind, records, self._key, self._check,
                                  self._origins))
        return records

    def origin(self, name: str) -> str:
        """The distribution that registered ``name`` (``study`` for a built-in)."""
        self.get(name)
        return self._origins[name]

    def all(self) -> dict[str, _T]:
        """Every record by name: the built-ins, then the plug-ins'."""
        return dict(self._records)

    def get(self, name: str) -> _T:
        """The record called ``name``.

        Raises
        ------
        UnknownRecord
            (or the registry's ``error``) with the registered names, if there is none.
        """
        try:
            return self._records[name]
        except KeyError:
            raise self._error(f"unknown {self.what} {name!r} ({self.what}s: "
                              f"{', '.join(self._records)})") from None


def registries() -> list[Registry[Any]]:
    """Every registry of the package: the :class:`Registry` objects of each room's registry
    module (``study/<room>/registry.py``, imported now; they load no record until asked), in
    room order."""
    import importlib
    import importlib.util
    import pkgutil

    import study

    found: list[Registry[Any]] = []
    for info in sorted(pkgutil.iter_modules(study.__path__), key=lambda m: m.name):
        if not info.ispkg:
            continue
        name = f"study.{info.name}.{_REGISTRY_MODULE}"
        if importlib.util.find_spec(name) is None:
            continue
        module = importlib.import_module(name)
        found += [value for value in vars(module).values() if isinstance(value, Registry)]
    return found


def groups() -> tuple[str, ...]:
    """The entry-point groups the registries read (:func:`registries`), one per plug-in
    kind."""
    return tuple(registry.group for registry in registries())
