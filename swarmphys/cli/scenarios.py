"""``swarmphys scenarios``: the built-in scenarios, by name, with their descriptions."""

from __future__ import annotations


def add_parser(sub) -> None:
    p = sub.add_parser("scenarios", help="list the built-in scenarios",
                       description="List the scenarios shipped with swarmphys. Give a name "
                                   "wherever a scenario file is accepted (swarmphys run "
                                   "square9); an existing file of that name wins.")
    p.add_argument("--path", action="store_true",
                   help="also print each built-in's file, e.g. to copy it and edit the copy")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..spec.catalog import describe

    rows = describe()
    width = max(len(name) for name, _, _ in rows)
    for name, text, path in rows:
        print(f"{name:<{width}}  {text}")
        if args.path:
            print(f"{'':<{width}}  {path}")
    return 0
