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
    own ``description`` key, read from the YAML alone: validating every built-in would
    take seconds and load numba and pydantic's models (each is validated by the tests
    and wherever it is run). Here, not in ``spec/catalog.py``, which ``spec/loading.py``
    resolves names with (issue 25)."""
    import yaml

    from ..spec.catalog import SUFFIX, folder, names

    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    rows = []
    for name in names():
        path = folder() / f"{name}{SUFFIX}"
        data = yaml.load(path.read_text(encoding="utf-8"), Loader=loader)  # noqa: S506
        rows.append((name, str(data.get("description", "")), path))
    return rows
