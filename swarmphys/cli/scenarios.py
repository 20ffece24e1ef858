"""``swarmphys scenarios``: the built-in scenarios, by name, with their descriptions."""

from __future__ import annotations

from pathlib import Path


def add_parser(sub) -> None:
    p = sub.add_parser("scenarios", help="list the built-in scenarios",
                       description="List the scenarios shipped with swarmphys. Give a name "
                                   "wherever a scenario file is accepted (swarmphys run "
                                   "square9); an existing file of that name wins.")
    p.add_argument("--path", action="store_true",
                   help="also print each built-in's file, e.g. to copy it and edit the copy")
    p.set_defaults(func=run)


def run(args) -> int:
    rows = describe()
    width = max(len(name) for name, _, _ in rows)
    for name, text, path in rows:
        print(f"{name:<{width}}  {text}")
        if args.path:
            print(f"{'':<{width}}  {path}")
    return 0


def describe() -> list[tuple[str, str, Path]]:
    """(name, description, file) of every built-in; the description is the scenario's
    own ``description`` key. Here, not in ``spec/catalog.py``: the catalog is what
    ``spec/loading.py`` resolves names with, so loading from it would be an import
    cycle (issue 25)."""
    from ..spec.catalog import SUFFIX, folder, names
    from ..spec.loading import load_scenario

    rows = []
    for name in names():
        path = folder() / f"{name}{SUFFIX}"
        rows.append((name, load_scenario(path).description, path))
    return rows
