"""The project's exceptions: one root, a subclass per kind of failure.

The command line turns :class:`ScenarioError` and :class:`UsageError` into a
message and exit code 2, :class:`SimulationError` into exit code 1.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from contextlib import contextmanager


class SwarmphysError(Exception):
    """Root of every error swarmphys raises on purpose: catch it to catch them all."""


class UsageError(SwarmphysError):
    """A command was called wrongly (bad option value, missing file argument)."""


class ArgumentError(UsageError, ValueError):
    """A Python call got a value it cannot take: a robot index out of range, a force
    that is not a finite number ≥ 0, a position of the wrong shape. Raised before the
    value reaches pymunk, whose C library would abort the process on some of them;
    also a ``ValueError``, as numpy's and Python's own are."""


class ScenarioError(SwarmphysError):
    """A scenario is invalid; ``str(e)`` is one line ``file:line: key: message``.

    The command line prints it and exits with code 2.

    Attributes:
        message: what was found and what was expected.
        file: path of the YAML file, or None for data built in Python.
        line: 1-based line in that file, or None when unknown.
        key: dotted key (``"robots.lidar.rays"``), or ``""`` for the whole document.
    """

    def __init__(self, message: str, *, file: str | None = None, line: int | None = None,
                 key: str = "") -> None:
        self.message = message
        self.file = file
        self.line = line
        self.key = key
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = self.file or "<scenario>"
        if self.line is not None:
            where += f":{self.line}"
        if self.key:
            where += f": {self.key}"
        return f"{where}: {self.message}"


class SimulationError(SwarmphysError):
    """Something went wrong inside a run (a behavior's bad output, non-finite state,
    an engine failure). The command line prints it and exits with code 1."""


class MissingDependencyError(UsageError):
    """An option needs an optional dependency that is not installed; the message
    names the extra that installs it (``pip install 'swarmphys[video]'``)."""


def key_path(key: str) -> tuple:
    """A dotted key as the line map's path: list indices as ints (``robots.1.formation``)."""
    return tuple(int(p) if p.isdecimal() else p for p in key.split("."))


def override_of(key: str, overrides: Iterable[str]) -> str | None:
    """The ``--set K=V`` text (of ``overrides``) that set ``key``, a key inside it or a
    section holding it, if any: an error about ``key`` is that ``--set``'s."""
    for text in overrides:
        okey = text.partition("=")[0].strip()
        if key == okey or key.startswith(okey + ".") or okey.startswith(key + "."):
            return text
    return None


@contextmanager
def naming_file(path: str | os.PathLike, lines: Callable[[], dict] | None = None,
                overrides: Iterable[str] = ()):
    """Re-raise a :class:`ScenarioError` that names no file (one from building the
    world: a formation that does not fit) as one that names the ``--set`` of
    ``overrides`` that set its key (:func:`override_of`), else ``path`` and the line
    of its key when ``lines()`` (key tuple → line, read only on an error) has it."""
    try:
        yield
    except ScenarioError as e:
        if e.file is not None:
            raise
        over = override_of(e.key, overrides) if e.key else None
        if over is not None:
            raise ScenarioError(e.message, file=f"--set {over}", key=e.key) from None
        line = e.line
        if line is None and e.key and lines is not None:
            try:
                line = lines().get(key_path(e.key))
            except ScenarioError:
                pass
        raise ScenarioError(e.message, file=os.fspath(path), line=line, key=e.key) from None
