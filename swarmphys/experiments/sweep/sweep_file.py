"""Sweep files: a YAML file with one ``sweep:`` block that names a scenario and
its grid, read into a :class:`SweepSpec` with errors naming the file, line and key."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ...errors import ScenarioError, UsageError
from ...spec.catalog import builtin_path
from .grid import parse_values, value_text


@dataclass
class SweepSpec:
    """What a sweep file asks for. Format (YAML)::

        sweep:
          scenario: square9.yaml            # relative to this file
          params:                           # a range text, a list, or one value
            behaviors.avoid_collision.weight: 0.1:10:0.1
            behaviors.move_to_goal.weight: [0.1, 0.2, 0.3]
          seeds: 3                          # optional, default 1
          seed: 1                           # optional, overrides the scenario's seed
          set: {robots.count: 16}           # optional, like --set (or a list of "K=V")
    """

    scenario: str
    params: dict[str, list]
    seeds: int | None = None
    seed: int | None = None
    overrides: list[str] = field(default_factory=list)


_SPEC_KEYS = ("scenario", "params", "seeds", "seed", "set")


def read_sweep_file(path: str, data: Any, text: str) -> SweepSpec | None:
    """The :class:`SweepSpec` of a parsed YAML file, or None if it has no ``sweep:`` block."""
    if not (isinstance(data, dict) and "sweep" in data):
        return None

    def bad(message: str, key: str = "sweep") -> ScenarioError:
        return ScenarioError(message, file=path, line=lines.get(tuple(key.split("."))), key=key)

    lines: dict = {("sweep",): 1}
    node = yaml.compose(text, Loader=yaml.SafeLoader)
    raw: dict[str, str] = {}  # params given as plain text, read before YAML's base-60 ints
    for k, v in node.value:
        lines[(k.value,)] = k.start_mark.line + 1
        if k.value == "sweep" and isinstance(v, yaml.MappingNode):
            for k2, v2 in v.value:
                lines[("sweep", k2.value)] = k2.start_mark.line + 1
                if k2.value == "params" and isinstance(v2, yaml.MappingNode):
                    for k3, v3 in v2.value:
                        lines[("sweep", "params", k3.value)] = k3.start_mark.line + 1
                        if isinstance(v3, yaml.ScalarNode):
                            raw[k3.value] = v3.value
    if set(data) != {"sweep"}:
        extra = sorted(set(data) - {"sweep"})
        raise bad(f"a sweep file holds only 'sweep:'; found also {', '.join(extra)} "
                  "(put the scenario in its own file and name it in sweep.scenario)")
    block = data["sweep"]
    if not isinstance(block, dict):
        raise bad("expected a mapping with scenario, params, seeds, seed, set")
    for key in block:
        if key not in _SPEC_KEYS:
            raise bad(f"unknown key; expected one of: {', '.join(_SPEC_KEYS)}", f"sweep.{key}")
    scenario = block.get("scenario")
    if not isinstance(scenario, str):
        raise bad("expected the path of the scenario file", "sweep.scenario")
    params = block.get("params")
    if not isinstance(params, dict) or not params:
        raise bad("expected a mapping of dotted keys to values", "sweep.params")
    out: dict[str, list] = {}
    for key, value in params.items():
        try:
            if isinstance(value, list):
                out[str(key)] = value
            else:
                out[str(key)] = parse_values(raw.get(key, value_text(value)))
        except UsageError as e:
            raise bad(str(e), f"sweep.params.{key}") from None
    for key in ("seeds", "seed"):
        v = block.get(key)
        if v is not None and (not isinstance(v, int) or isinstance(v, bool) or v < 0
                              or (key == "seeds" and v < 1)):
            raise bad("expected a positive integer" if key == "seeds"
                      else "expected a non-negative integer", f"sweep.{key}")
    sets = block.get("set") or []
    if isinstance(sets, dict):
        sets = [f"{k}={value_text(v)}" for k, v in sets.items()]
    elif not (isinstance(sets, list) and all(isinstance(s, str) for s in sets)):
        raise bad("expected a mapping of dotted keys to values, or a list of 'K=V'",
                  "sweep.set")
    beside = Path(path).parent / scenario  # a built-in name when no such file is there
    if os.path.lexists(beside) or builtin_path(scenario) is None:
        scenario = str(beside)
    return SweepSpec(scenario=scenario, params=out, seeds=block.get("seeds"),
                     seed=block.get("seed"), overrides=list(sets))
