"""``swarmphys schema``: print the JSON Schema of the scenario format."""

from __future__ import annotations

import json


def add_parser(sub) -> None:
    p = sub.add_parser("schema", help="print the JSON Schema of the scenario format",
                       description="Print the JSON Schema of scenario files. Point a YAML "
                                   "language server at it, e.g. with a first line "
                                   "'# yaml-language-server: $schema=scenario.schema.json'.")
    p.add_argument("-o", "--out", "--output", dest="output", default=None, metavar="FILE",
                   help="write to this file instead of stdout")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..output.files import check, write_text
    from ..spec.schema import scenario_json_schema

    text = json.dumps(scenario_json_schema(), indent=2)
    if args.output:
        check(args.output, "-o")
        write_text(args.output, text + "\n", f"-o {args.output}")
    else:
        print(text)
    return 0
