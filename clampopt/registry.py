"""Registries: the single source of truth for every user-selectable choice.

A choice the user makes by name — the stability criterion, the optimiser method, the
workpiece model, the contact law of a fixture element, the chatter discretisation — is one class registered here under
that name, in the module that implements it. Config validation, the CLI's choices and help
text, and the descriptions written into result files all read these registries, so adding a
criterion (say) is one new class with a ``@CRITERIA.register`` line and nothing else.

Registries load their implementing modules lazily (on the first look-up), so the schema can
validate against them without import cycles.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Generic, Iterator, TypeVar

T = TypeVar("T")


class UnknownChoiceError(ValueError):
    """A name that no entry of a registry carries; the message lists what is allowed."""

    def __init__(self, kind: str, name: object, names: tuple[str, ...]):
        self.kind, self.name, self.names = kind, name, names
        super().__init__(f"{kind} {name!r}: use one of {', '.join(names)}")


@dataclass(frozen=True)
class Entry(Generic[T]):
    name: str
    description: str
    obj: T


class Registry(Generic[T]):
    """Named entries of one kind (``register`` as a class decorator, ``get`` by name)."""

    def __init__(self, kind: str, modules: tuple[str, ...]):
        self.kind = kind
        self._modules = modules
        self._entries: dict[str, Entry[T]] = {}
        self._aliases: dict[str, str] = {}
        self._loaded = False

    def register(self, name: str, description: str, aliases: tuple[str, ...] = ()):
        """Class (or function) decorator: register ``obj`` under ``name``."""

        def deco(obj: T) -> T:
            if name in self._entries and self._entries[name].obj is not obj:
                raise ValueError(f"{self.kind} {name!r} registered twice")
            self._entries[name] = Entry(name, description, obj)
            for a in aliases:
                self._aliases[a] = name
            return obj

        return deco

    def _load(self) -> None:
        if not self._loaded:
            self._loaded = True
            for m in self._modules:
                importlib.import_module(m)

    def canonical(self, name: str) -> str:
        """The registered name for ``name`` (aliases resolved); raises :class:`UnknownChoiceError`."""
        self._load()
        if name in self._entries:
            return name
        if name in self._aliases:
            return self._aliases[name]
        raise UnknownChoiceError(self.kind, name, self.names())

    def get(self, name: str) -> T:
        return self._entries[self.canonical(name)].obj

    def names(self) -> tuple[str, ...]:
        self._load()
        return tuple(self._entries)

    def describe(self) -> dict[str, str]:
        self._load()
        return {e.name: e.description for e in self._entries.values()}

    def help(self) -> str:
        """One line a choice, for CLI help: ``name: description; ...``."""
        return "; ".join(f"{n}: {d}" for n, d in self.describe().items())

    def __iter__(self) -> Iterator[Entry[T]]:
        self._load()
        return iter(self._entries.values())

    def __contains__(self, name: object) -> bool:
        self._load()
        return name in self._entries or name in self._aliases


CRITERIA: Registry = Registry("criterion", ("clampopt.checks.criteria",))
OPTIMIZERS: Registry = Registry("optimiser method", ("clampopt.study.optimize", "clampopt.study.certify"))
WORKPIECE_MODELS: Registry = Registry("workpiece model", ("clampopt.model.workpiece_models",))
CONTACT_LAWS: Registry = Registry("contact law", ("clampopt.model.contact_laws",))
CHATTER_METHODS: Registry = Registry("chatter method", ("clampopt.checks.chatter",))
#: the tool-path sources, by ``case.tool_path.source``: ``sample(case, pass_index, spacing_m) -> PassSamples``.
#: The one seam between the model, which reads :class:`clampopt.toolpath.source.PassSamples`, and the sources
#: above it (the stripe generator, G-code): the model looks a source up here and imports none of them.
PASS_SOURCES: Registry = Registry("tool-path source", ("clampopt.toolpath.stripes", "clampopt.toolpath.passes"))
#: measured FRF files, by format: a reader class with ``suffixes`` and ``read(path, units)`` (:mod:`clampopt.frf`)
FRF_FORMATS: Registry = Registry("FRF file format", ("clampopt.frf.formats",))
