"""What the sensor and drive registries share: name → (class, parameter model), the
built-ins found by module name on the first look, and pydantic's errors of a section
re-rooted at its key."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ValidationError

from ..errors import SwarmphysError


@dataclass(frozen=True)
class Entry:
    name: str
    cls: type
    """The registered class (a sensor or a drive)."""
    params: type[BaseModel]
    """The model its scenario section is validated into."""


class Registry:
    """Registered classes of one kind (``what``: "sensor", "drive"), each with the model
    of its scenario section; ``builtins`` are the modules of the shipped ones, imported
    (so registered) on the first look, as plugins are."""

    def __init__(self, what: str, base: type[BaseModel], builtins: Iterable[str]) -> None:
        self.what, self.base = what, base
        self.builtins = tuple(builtins)
        self._entries: dict[str, Entry] = {}
        self._loaded = False

    def decorator(self, name: str, params: type[BaseModel], taken: Callable[[str], bool]
                  ) -> Callable[[type], type]:
        """The decorator that registers a class under ``name`` with ``params``;
        ``taken(name)``: the name is one the scenario already gives a meaning."""

        def deco(cls: type) -> type:
            self._load()
            if name in self._entries or taken(name):
                raise SwarmphysError(f"{self.what} {name!r} is already registered")
            if not (isinstance(params, type) and issubclass(params, self.base)):
                raise SwarmphysError(f"{self.what} {name!r}: params must be a "
                                     f"{self.base.__name__} subclass")
            cls.name = name
            self._entries[name] = Entry(name, cls, params)
            return cls

        return deco

    def _load(self) -> None:
        if not self._loaded:
            self._loaded = True
            for module in self.builtins:
                importlib.import_module(module)

    def remove(self, name: str) -> None:
        self._entries.pop(name, None)

    def entries(self) -> dict[str, Entry]:
        self._load()
        return dict(self._entries)


def prefixed_errors(error: ValidationError, *prefix: Any) -> list[dict[str, Any]]:
    """``error``'s details with ``prefix`` before each location, for a section validated
    on its own and reported where it sits in the scenario."""
    out = []
    for err in error.errors(include_url=False):
        detail = {"type": err["type"], "loc": (*prefix, *err["loc"]), "input": err["input"]}
        if "ctx" in err:
            detail["ctx"] = err["ctx"]
        out.append(detail)
    return out
