"""The built-in scenarios: YAML files shipped inside the package (``swarmphys/scenarios``,
which a checkout also shows as the top-level ``scenarios/``).

A built-in's name is its path below that folder without ``.yaml``, ``/`` between
folders: ``square9``, ``paper/square9``, ``leader_failure/physical``. Wherever a
scenario file is accepted, an existing path wins and a built-in name is tried
next, so ``swarmphys run square9`` works from any folder and a file of your own
named ``square9`` is never shadowed.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from ..errors import ScenarioError

SUFFIX = ".yaml"


def folder() -> Path:
    """The built-ins' folder on disk (a wheel or an editable install; not a zip)."""
    return Path(str(resources.files("swarmphys") / "scenarios"))


def names() -> list[str]:
    """Every built-in's name, sorted."""
    root = folder()
    return sorted(p.relative_to(root).with_suffix("").as_posix()
                  for p in root.rglob(f"*{SUFFIX}"))


def builtin_path(name: str) -> Path | None:
    """The file of the built-in ``name`` (``.yaml`` optional), None if there is none."""
    stem = name.removesuffix(SUFFIX)
    if stem in names():
        return folder() / f"{stem}{SUFFIX}"
    return None


def resolve(spec: str | os.PathLike) -> str:
    """A scenario argument as a file path: ``spec`` itself when it exists, else the
    built-in of that name; neither is a :class:`ScenarioError` listing the built-ins."""
    text = os.fspath(spec)
    if os.path.lexists(text):
        return text
    found = builtin_path(str(text))
    if found is not None:
        return str(found)
    raise ScenarioError(f"file not found, and not a built-in scenario name (built-ins: "
                        f"{', '.join(names())}; `swarmphys scenarios` describes them)",
                        file=text)
