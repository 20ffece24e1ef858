"""A sweep's values and grid: ``--param`` texts to values, every combination of
them, each value back as the ``--set`` text that reads it exactly, and the seeds."""

from __future__ import annotations

import itertools
import re
from decimal import Decimal
from typing import Any

import numpy as np
import yaml

from ...errors import UsageError

_NUMBER = re.compile(r"[-+]?(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?")
_INTEGER = re.compile(r"[-+]?\d+")
MAX_VALUES = 1_000_000


def parse_values(text: str) -> list:
    """``"START:STOP:STEP"`` (inclusive) or ``"v1,v2,..."`` (YAML scalars) → values.

    Ranges are counted in decimal, without floating-point drift: ``0.1:10:0.1``
    is exactly 100 values and the third is the float ``0.3``. A range of
    integers (``1:9:2``) gives ints.
    """
    text = str(text).strip()
    parts = [p.strip() for p in text.split(":")]
    if len(parts) > 1 and "," not in text:
        if len(parts) != 3 or not all(_NUMBER.fullmatch(p) for p in parts):
            raise UsageError(f"range {text!r}: expected START:STOP:STEP with numbers, "
                             "e.g. 0.1:10:0.1")
        return _range(*parts)
    values = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            raise UsageError(f"values {text!r}: expected v1,v2,... with no empty item")
        try:
            values.append(yaml.safe_load(part))
        except yaml.YAMLError:
            raise UsageError(f"value {part!r} in {text!r} is not a YAML scalar") from None
    return values


def _range(start: str, stop: str, step: str) -> list:
    a, b, s = Decimal(start), Decimal(stop), Decimal(step)
    where = f"range {start}:{stop}:{step}"
    if s <= 0:
        raise UsageError(f"{where}: STEP must be positive")
    if b < a:
        raise UsageError(f"{where}: STOP is below START")
    n = int((b - a) // s) + 1
    if n > MAX_VALUES:
        raise UsageError(f"{where}: {n} values, more than {MAX_VALUES}")
    kind = int if all(_INTEGER.fullmatch(p) for p in (start, stop, step)) else float
    return [kind(a + i * s) for i in range(n)]


def expand_grid(params: dict[str, list]) -> list[dict]:
    """Every combination of the values, as ``{key: value}``; the first key varies slowest."""
    keys = list(params)
    return [dict(zip(keys, combo)) for combo in itertools.product(*(params[k] for k in keys))]


def value_text(value: Any) -> str:
    """The YAML text of a value, as ``--set KEY=TEXT`` reads it back exactly."""
    if isinstance(value, np.generic):
        value = value.item()
    text = yaml.safe_dump(value, default_flow_style=True, width=float("inf"))
    return text.removesuffix("\n").removesuffix("\n...")


def seed_list(base: int, n: int) -> list[int]:
    """The seeds of a sweep with ``--seeds n`` from the scenario's seed ``base``."""
    return [base + k for k in range(n)]
