"""pydantic's validation errors in the project's words: what was expected, with a
"did you mean" where a name was mistyped, never pydantic's own phrasing ("Input tag
… found using 'type' does not match …", "Input should be a valid dictionary or
instance of Target"). :func:`swarmphys.spec.loading` adds the file, line and key.
"""

from __future__ import annotations

import difflib
import re
from typing import Any

_QUOTED = re.compile(r"'([^']*)'")


def did_you_mean(name: str, choices: list[str]) -> str:
    """``"; did you mean 'x'?"`` for the closest choice, or ``""``."""
    close = difflib.get_close_matches(str(name), choices, n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


def _one_of(choices: list[str]) -> str:
    return ", ".join(repr(c) for c in choices)


def _then(hint: str) -> str:
    """What follows a name: its did-you-mean (``"; did you mean 'x'? "``) or ``"; "``."""
    return f"{hint} " if hint else "; "


NO_FOUND = ("union_tag_invalid", "union_tag_not_found", "missing", "literal_error",
            "too_short", "too_long", "unknown_behavior")
"""Error types whose message already names what was found (or where nothing was)."""


def plain(error: dict[str, Any]) -> str | None:
    """The message for one of ``ValidationError.errors()``, or None to keep the
    caller's (our own checks' messages, already in our words)."""
    kind, ctx = error["type"], error.get("ctx") or {}
    found = error.get("input")
    if kind == "union_tag_invalid":
        disc = ctx.get("discriminator", "'type'").strip("'")
        tags = _QUOTED.findall(str(ctx.get("expected_tags", "")))
        tag = ctx.get("tag")
        return f"unknown {disc} {tag!r}{_then(did_you_mean(tag, tags))}expected one of: " \
               f"{_one_of(tags)}"
    if kind == "union_tag_not_found":
        disc = ctx.get("discriminator", "'type'").strip("'")
        return f"needs a {disc!r} key"
    if kind in ("model_type", "model_attributes_type", "dict_type", "mapping_type"):
        return "expected a mapping (key: value, ...)"
    if kind == "unknown_behavior":
        return behavior_hint(error.get("msg", ""))
    if kind == "literal_error":
        choices = _QUOTED.findall(str(ctx.get("expected", "")))
        if choices:
            hint = did_you_mean(found, choices) if isinstance(found, str) else ""
            return f"found {found!r}{_then(hint)}expected {ctx['expected']}"
    if kind in ("int_parsing", "int_type"):
        return "expected an integer"
    if kind == "int_from_float":
        return "expected an integer (no fractional part)"
    if kind in ("float_parsing", "float_type"):
        return "expected a number"
    if kind == "finite_number":
        return "expected a finite number"
    if kind in ("bool_parsing", "bool_type"):
        return "expected true or false"
    if kind == "string_type":
        return "expected text"
    if kind in ("list_type", "tuple_type", "iterable_type"):
        return "expected a list ([a, b, ...])"
    if kind == "missing":
        return "required key missing"
    if kind in ("too_short", "too_long"):
        bound = ctx.get("min_length") if kind == "too_short" else ctx.get("max_length")
        word = "at least" if kind == "too_short" else "at most"
        items = "item" if bound == 1 else "items"
        return f"expected {word} {bound} {items}, found {ctx.get('actual_length')}"
    msg = error.get("msg", "")
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        return "expected a number " + msg.removeprefix("Input should be ")
    if msg.startswith("Input should be "):
        return "expected " + msg.removeprefix("Input should be ")
    return None


def unknown_key(path: tuple, data: Any) -> str | None:
    """A key that cannot be there for a reason worth saying: ``motion`` or
    ``pushable`` on a wall (walls are static; only circles, boxes and polygons move)."""
    if not path or path[-1] not in ("motion", "pushable"):
        return None
    node = data
    for part in path[:-1]:
        if isinstance(node, dict):
            node = node.get(part)
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            node = node[part]
        else:
            return None
    if isinstance(node, dict) and node.get("type") == "wall":
        what = "move" if path[-1] == "motion" else "be pushed"
        return (f"walls cannot {what}: a wall is static; give the {path[-1]} to a circle, "
                "box or polygon obstacle")
    return None


_UNKNOWN_BEHAVIOR = re.compile(r"unknown behavior '([^']+)'; registered: ([\w, ]+)")


def behavior_hint(msg: str) -> str:
    """Our check's "unknown behavior 'x'; registered: a, b" with a did-you-mean added."""
    m = _UNKNOWN_BEHAVIOR.search(msg)
    if not m or "did you mean" in msg:
        return msg
    names = [n.strip() for n in m.group(2).split(",")]
    hint = did_you_mean(m.group(1), names)
    if not hint:
        return msg
    return msg.replace(f"unknown behavior {m.group(1)!r}; ",
                       f"unknown behavior {m.group(1)!r}{hint} ", 1)
