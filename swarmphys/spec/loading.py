"""Reading scenarios: YAML files (safe loader only), ``--set`` overrides, and
error messages that point at the file, the line and the dotted key.
"""

from __future__ import annotations

import copy
import difflib
import functools
import json
import os
import re
import typing
from typing import Any

import yaml
from pydantic import BaseModel, Discriminator, Tag, ValidationError

from ..errors import ScenarioError, override_of
from . import messages
from .catalog import resolve
from .scenario import MAX_GROUPS, MAX_OBSTACLE_SHAPES, MAX_ROBOTS, Robots, Scenario

OVERRIDE = "--set"

MAX_DEPTH = 32
"""Deepest nesting of mappings and lists a scenario may have (a real one has ~6)."""
MAX_VALUES = 2_000_000
"""Most values (scalars, mappings, lists) a document may expand to once YAML
aliases are followed; stops 'billion laughs' documents before they expand."""
MAX_FILE_BYTES = 4 * 2**20
"""Largest scenario file, bytes; reading stops past it (a FIFO or ``/dev/zero`` never
ends). 4 MiB holds 100,000 explicit robot positions of 40 characters each."""
MAX_PROBLEMS = 20
"""Validation problems listed in one error message; the rest are counted."""


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [n for kv in node.value for n in kv]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


def _check_size(root: yaml.Node, file: str) -> None:
    """Refuse documents nested deeper than MAX_DEPTH, expanding (through aliases)
    to more than MAX_VALUES values, or containing themselves. Iterative, and
    linear in the size of the text: each node is measured once."""
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    on_path: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        k = id(node)
        kids = _children(node)
        line = node.start_mark.line + 1
        if done:
            on_path.discard(k)
            size[k] = 1 + sum(size[id(c)] for c in kids)
            depth[k] = 1 + max((depth[id(c)] for c in kids), default=0)
            if depth[k] > MAX_DEPTH:
                raise ScenarioError(f"nested deeper than {MAX_DEPTH} levels", file=file,
                                    line=line)
            if size[k] > MAX_VALUES:
                raise ScenarioError(f"the document expands to more than {MAX_VALUES:,} "
                                    f"values (through YAML aliases)", file=file, line=line)
            continue
        if k in size:
            continue
        on_path.add(k)
        stack.append((node, True))
        for c in kids:
            if id(c) in on_path:
                raise ScenarioError("a YAML alias refers to the value that contains it",
                                    file=file, line=c.start_mark.line + 1)
            if id(c) not in size:
                stack.append((c, False))


def _line_map(node: yaml.Node, prefix: tuple = (), out: dict | None = None,
              seen: set | None = None) -> dict:
    """Dotted path tuple → 1-based line of the key (or item) that starts it.

    An aliased value is mapped where it first appears only, so a document's
    map is no larger than its text.
    """
    out = {} if out is None else out
    seen = set() if seen is None else seen
    if id(node) in seen:
        return out
    seen.add(id(node))
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            key = k.value if isinstance(k, yaml.ScalarNode) else str(k.value)
            path = prefix + (key,)
            out[path] = k.start_mark.line + 1
            out.setdefault(path + ("<value>",), v.start_mark.line + 1)
            _line_map(v, path, out, seen)
    elif isinstance(node, yaml.SequenceNode):
        for i, v in enumerate(node.value):
            out[prefix + (i,)] = v.start_mark.line + 1
            _line_map(v, prefix + (i,), out, seen)
    return out


_SafeLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
"""libyaml's parser when PyYAML has it (about ten times faster), else PyYAML's own."""


MERGE = "tag:yaml.org,2002:merge"


def key_kind(key: Any) -> str:
    """How a key that is not a string reads: ``null (~)``, ``the integer 1``, ..."""
    if key is None:
        return "null (~)"
    names = {bool: "the boolean", int: "the integer", float: "the number"}
    return f"{names.get(type(key), 'the ' + type(key).__name__)} {key!r}"


class _UniqueKeyLoader(_SafeLoader):
    """SafeLoader that refuses duplicate keys instead of silently keeping the last, and
    keys that are not strings (the scenario's keys are names; JSON, which the scenario
    hash uses, has only string keys). YAML merge keys (``<<: *defaults``) are merged
    as YAML says: an explicit key wins over a merged one, and of several merged
    mappings the first wins (PyYAML's ``flatten_mapping``)."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for k, _ in node.value:
            if k.tag == MERGE:
                continue
            key = self.construct_object(k, deep=True)
            if not isinstance(key, str):
                raise yaml.constructor.ConstructorError(
                    None, None, f"a key must be a string (a name), found {key_kind(key)}; "
                    "quote it if it is meant as a name", k.start_mark)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", k.start_mark)
            seen.add(key)
        if isinstance(node, yaml.MappingNode):
            self.flatten_mapping(node)
        return super().construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))
"""Numbers with an exponent are floats, as in YAML 1.2 and JSON: YAML 1.1 (PyYAML)
reads ``1e6`` and ``1.0e6`` as strings, which the scenario's strict number types
refuse (a quoted ``"1e6"`` stays a string, and is refused)."""


def _load_checked(text: str, file: str) -> tuple[Any, yaml.Node | None]:
    """Parse once: compose, check the size (:func:`_check_size`), construct."""
    loader = _UniqueKeyLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None, None
        _check_size(node, file)
        return loader.construct_document(node), node
    finally:
        loader.dispose()


def _parse_yaml(text: str, file: str) -> tuple[Any, dict]:
    try:
        data, node = _load_checked(text, file)
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        line = mark.line + 1 if mark is not None else None
        what = e.problem or e.context or "invalid YAML"
        if "could not determine a constructor" in str(what):
            what = f"{what} (only plain YAML is allowed; object tags are refused)"
        raise ScenarioError(f"YAML error: {what}", file=file, line=line) from None
    except yaml.YAMLError as e:
        raise ScenarioError(f"YAML error: {e}", file=file) from None
    except (RecursionError, ValueError, TypeError, OverflowError) as e:
        raise ScenarioError(f"YAML error: {type(e).__name__}: {e}", file=file) from None
    return data, (_line_map(node) if node is not None else {})


def parse_override(text: str) -> tuple[str, Any]:
    """``"a.b.c=value"`` → ``("a.b.c", value)``, the value read as a YAML scalar/flow."""
    key, value = _parsed_override(text)
    return key, copy.deepcopy(value) if isinstance(value, dict | list) else value


@functools.lru_cache(maxsize=4096)
def _parsed_override(text: str) -> tuple[str, Any]:
    """:func:`parse_override`, read once per text: a sweep's workers validate every run's
    ``--set`` texts, most of them the same few (a YAML parse is about 50 µs). A failure is
    not kept: it is raised again, the same, at each call."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key or any(not part for part in key.split(".")):
        raise ScenarioError(f"expected KEY=VALUE with a dotted key, found {text!r}",
                            file=OVERRIDE)
    try:
        value, _ = _load_checked(raw, OVERRIDE)
    except ScenarioError as e:
        raise ScenarioError(f"value {raw[:60]!r}: {e.message}", file=OVERRIDE, key=key) from None
    except yaml.YAMLError as e:
        raise ScenarioError(f"value {raw!r} is not valid YAML: {e}", file=OVERRIDE,
                            key=key) from None
    except (RecursionError, ValueError, TypeError, OverflowError) as e:
        raise ScenarioError(f"value {raw!r} is not valid YAML: {e}", file=OVERRIDE,
                            key=key) from None
    return key, value


def apply_override(data: dict, key: str, value: Any) -> dict:
    """Return a copy of ``data`` with the dotted ``key`` set to ``value``; ``data`` is
    left as it was.

    Integer parts index lists (``obstacles.0.radius``); missing mappings are
    created so that validation, not this function, reports unknown keys. Only the
    mappings and lists on the key's path are new; the rest is shared with ``data``
    (a deep copy of the whole document for each ``--set`` was most of a sweep's
    validation, docs/notes/performance.md), so neither is to be changed in place.
    """
    out = _fresh(data)
    node: Any = out
    parts = key.split(".")
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        where = ".".join(parts[: depth + 1])
        if isinstance(node, list):
            idx = int(part) if part.isdecimal() else -1
            if not 0 <= idx < len(node):
                raise ScenarioError(f"expected a list index from 0 to {len(node) - 1}, found "
                                    f"{part!r}" if node else
                                    f"the list is empty, found index {part!r}",
                                    file=OVERRIDE, key=where)
            if last:
                node[idx] = value
            else:
                child = _fresh(node[idx])
                node[idx] = child
                node = child
        elif isinstance(node, dict):
            if last:
                node[part] = value
            else:
                child = node.get(part)
                child = {} if child is None else _fresh(child)
                node[part] = child
                node = child
        else:
            raise ScenarioError(f"cannot set a key inside a {type(node).__name__}",
                                file=OVERRIDE, key=".".join(parts[:depth]))
    return out


def _fresh(node: Any) -> Any:
    """A new mapping or list holding ``node``'s items (anything else as it is)."""
    if isinstance(node, dict):
        return dict(node)
    return list(node) if isinstance(node, list) else node


def _loc_path(loc: tuple) -> tuple:
    """pydantic loc without its validator and union-member parts."""
    return tuple(part for part in loc if not (
        isinstance(part, str) and (part.startswith("function-") or "[" in part)))


def _describe(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _validation_error(err: ValidationError, data: Any, file: str | None, lines: dict,
                      overridden: dict[str, str]) -> ScenarioError:
    problems = []
    errors = err.errors(include_url=False)
    for e in errors[:MAX_PROBLEMS]:
        path, key = _strip_tags(_loc_path(tuple(e["loc"])), data)
        found = e.get("input", None)
        msg = e["msg"]
        voiced = messages.plain(e)
        if e["type"] == "value_error":
            # our own checks: the message says what is wrong, and checks across
            # sections name the key they mean at its start ("leader.id: 20 ...")
            msg = msg.removeprefix("Value error, ")
            named = _key_named_in(msg)
            if named is not None and len(named) > len(path):
                path, key = named, ".".join(str(p) for p in named)
                msg = msg.split(": ", 1)[1]
            msg = messages.behavior_hint(msg)
            if not isinstance(found, (dict, list)):
                msg = f"{msg}; found {_describe(found)}"
        elif e["type"] == "extra_forbidden":
            msg = messages.unknown_key(path, data) or "unknown key" + _did_you_mean(path, data)
        elif e["type"] == "invalid_key":   # the loc ends with the key itself
            path, key = path[:-1], ".".join(str(p) for p in path[:-1])
            msg = f"a key must be a string (a name), found {key_kind(found)}"
        elif e["type"] in messages.NO_FOUND:
            msg = voiced or msg  # it names what was found
        else:
            msg = f"{voiced or msg}; found {_describe(found)}"
        src, line = file, None
        over = _override_for(key, overridden)
        if over is None and e["type"] == "value_error":
            over = next(filter(None, (_override_for(k, overridden) for k in _keys_in(msg))),
                        None)
        if over is not None:
            src = f"{OVERRIDE} {over}"
        else:
            p = path
            while p and p not in lines:
                p = p[:-1]
            line = lines.get(p)
        problems.append(ScenarioError(msg, file=src, line=line, key=key))
    first = problems[0]
    if len(problems) > 1:
        more = "\n".join(str(p) for p in problems[1:])
        if len(errors) > MAX_PROBLEMS:
            more += f"\n... and {len(errors) - MAX_PROBLEMS} more problems"
        return ScenarioError(f"{first.message}\n{more}", file=first.file, line=first.line,
                             key=first.key)
    return first


def _key_named_in(msg: str) -> tuple | None:
    """The dotted key a message starts with (``"faults.0.robot: ..."``), if any."""
    head, sep, _ = msg.partition(": ")
    if not sep or not head or any(not p.isidentifier() and not p.isdecimal()
                                  for p in head.split(".")):
        return None
    return tuple(int(p) if p.isdecimal() else p for p in head.split("."))


_DOTTED = re.compile(r"\b[a-z_]+(?:\.(?:[a-z_]+|\d+))+\b")


def _keys_in(msg: str) -> list[str]:
    """The dotted scenario keys a check's message names besides its own
    (``arena.resolution: arena.map needs a resolution`` → ``arena.map``): a ``--set`` of
    one of them is what the error is about too."""
    return [k for k in _DOTTED.findall(msg) if k.split(".")[0] in Scenario.model_fields]


def _override_for(key: str, overridden: dict[str, str]) -> str | None:
    if not key:
        return next(iter(overridden.values()), None)
    return override_of(key, overridden.values())


def _strip_tags(path: tuple, data: Any) -> tuple[tuple, str]:
    """Drop discriminator tags pydantic inserts into locs (``formation.grid.spacing``)."""
    clean: list = []
    node = data
    for part in path:
        if isinstance(node, dict) and part not in node and isinstance(part, str) and \
                part in (node.get("type"), node.get("kind")):
            continue
        clean.append(part)
        if isinstance(node, dict):
            node = node.get(part)
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            node = node[part]
        else:
            node = None
    return tuple(clean), ".".join(str(p) for p in clean)


def _did_you_mean(path: tuple, data: Any) -> str:
    name = path[-1] if path else ""
    fields = _fields_at(Scenario, path[:-1], data)
    if not fields or not isinstance(name, str):
        return ""
    close = difflib.get_close_matches(name, fields, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return f"{hint or ';'} expected one of: {', '.join(sorted(fields))}"


def _fields_at(model: type, path: tuple, data: Any) -> list[str]:
    """Field names of the section at ``path``, for 'did you mean' hints."""
    from .behaviors import registered_behaviors

    current: Any = model
    node = data
    item_annotation = None  # a list's item type, resolved once the item is known
    for part in path:
        if isinstance(node, dict):
            node = node.get(part)
        elif isinstance(node, list) and isinstance(part, int) and part < len(node):
            node = node[part]
        if isinstance(part, int):
            if item_annotation is not None:
                current, item_annotation = _pick_model(item_annotation, node), None
            continue
        if current is model and part == "behaviors":
            current = "behaviors"
            continue
        if current == "behaviors":
            entry = registered_behaviors().get(part)
            current = entry.params if entry else None
            continue
        if not (isinstance(current, type) and issubclass(current, BaseModel)):
            return []
        field = current.model_fields.get(part)
        if field is None and current is Robots:   # a registered sensor's section
            from .sensors import registered_sensors

            entry = registered_sensors().get(part)
            current = entry.params if entry else None
            continue
        if field is None:
            return []
        current = _pick_model(field.annotation, node)
        if current is None and field is Robots.model_fields["drive"] and \
                isinstance(node, dict):   # a registered drive's mapping
            from .drives import registered_drives

            entry = registered_drives().get(node.get("type"))
            current = entry.params if entry else None
        if typing.get_origin(field.annotation) is list and isinstance(node, list):
            item_annotation = typing.get_args(field.annotation)[0]
    if current == "behaviors":
        return sorted(registered_behaviors())
    if isinstance(current, type) and issubclass(current, BaseModel):
        if current is Robots:   # and the sections of the registered sensors
            from .sensors import registered_sensors

            return [*current.model_fields, *registered_sensors()]
        return list(current.model_fields)
    return []


def _pick_model(annotation: Any, node: Any) -> Any:
    """The BaseModel class an annotation stands for, choosing a union arm by ``type``."""
    args = typing.get_args(annotation)
    origin = typing.get_origin(annotation)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    if origin is typing.Annotated:
        arm = _tagged_arm(args[0], args[1:], node)
        return _pick_model(args[0] if arm is None else arm, node)
    if origin is list:
        return _pick_model(args[0], node)
    candidates = [a for a in args if a is not type(None)]
    models = [_pick_model(a, node) for a in candidates]
    models = list(dict.fromkeys(m for m in models
                                if isinstance(m, type) and issubclass(m, BaseModel)))
    if len(models) == 1:
        return models[0]
    for field in ("type", "kind"):
        tag = node.get(field) if isinstance(node, dict) else None
        for m in models:
            f = m.model_fields.get(field)
            if f is not None and tag in typing.get_args(f.annotation):
                return m
    return None


def _tagged_arm(union: Any, metadata: tuple, node: Any) -> Any:
    """The arm of a union with a callable ``Discriminator`` (an obstacle or a
    ``{random: ...}`` entry) that ``node`` is validated as, or None."""
    disc = next((m for m in metadata if isinstance(m, Discriminator)), None)
    if disc is None or not callable(disc.discriminator):
        return None
    tag = disc.discriminator(node)
    for arm in typing.get_args(union):
        if typing.get_origin(arm) is typing.Annotated and any(
                isinstance(m, Tag) and m.tag == tag for m in typing.get_args(arm)[1:]):
            return arm
    return None


def scenario_from_data(data: Any, *, file: str | None = None, lines: dict | None = None,
                       overrides: list[str] = (), seed: int | None = None,
                       base: str | None = None) -> Scenario:
    """Validate plain data into a [Scenario][swarmphys.Scenario].

    The same checks as a file, for scenarios built in Python (a dict as the
    YAML would give it). Missing keys take their defaults.

    Args:
        data: a mapping of scenario keys (None: the default scenario).
        file: the file the data came from, for error messages.
        lines: dotted key → line in ``file``, for error messages.
        overrides: ``KEY=VALUE`` texts as ``--set`` takes them, applied in order;
            VALUE is YAML (``behaviors.move_to_goal.weight=0.5``).
        seed: replaces the scenario's ``seed``.
        base: the folder relative paths in the data (``arena.map``) start from;
            default the folder of ``file`` (a file or a built-in's name), else the
            working folder.

    Returns:
        The validated, immutable scenario.

    Raises:
        ScenarioError: a key, type or value is wrong; the message names the key
            (and file and line when known) and what was expected.
    """
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ScenarioError(f"expected a mapping of scenario keys, found {_describe(data)}",
                            file=file, line=1)
    overridden: dict[str, str] = {}
    for text in overrides:
        key, value = parse_override(text)
        data = apply_override(data, key, value)
        overridden[key] = text
    if seed is not None:
        data = apply_override(data, "seed", seed)
        overridden["seed"] = f"seed={seed}"
    _check_lengths(data, file, lines or {}, overridden)
    if base is None and file is not None:
        base = folder_of(file)
    try:
        return Scenario.model_validate(data, context={"base": base})
    except ValidationError as e:
        raise _validation_error(e, data, file, lines or {}, overridden) from None


def folder_of(file: str) -> str | None:
    """The folder of a scenario file, or of the built-in scenario of that name."""
    try:
        path = resolve(file)
    except ScenarioError:
        return None
    return os.path.dirname(os.path.abspath(path)) if os.path.isfile(path) else None


def portable(data: Any, overrides: typing.Sequence[str], folder: str | None
             ) -> tuple[Any, tuple[str, ...]]:
    """``data`` and its ``--set`` texts with each relative ``arena.map`` made absolute
    against ``folder``, as validating them with ``base=folder`` resolves it.

    A worker process (a sweep's, a calibration's, a Dask worker) validates the data and
    texts with no file, so it would resolve a relative map against its working folder
    and miss the map of a run started anywhere but the scenario's folder. The resolved
    scenario holds the map absolute either way, so every scenario and its hash are the
    same. ``folder`` None (data that came from no file): both unchanged."""
    if folder is None:
        return data, tuple(overrides)
    arena = data.get("arena") if isinstance(data, dict) else None
    if isinstance(arena, dict) and _relative(arena.get("map")):
        data = {**data, "arena": {**arena, "map": _absolute(arena["map"], folder)}}
    return data, tuple(_portable_text(t, folder) for t in overrides)


def _relative(path: Any) -> bool:
    return isinstance(path, str) and not os.path.isabs(path)


def _absolute(path: str, folder: str) -> str:
    """The path :class:`~swarmphys.spec.arena.Arena` resolves ``path`` to from ``folder``."""
    return os.path.normpath(os.path.join(folder, path))


def _portable_text(text: str, folder: str) -> str:
    """A ``--set arena.map=PATH`` or ``--set arena={map: PATH, ...}`` with a relative
    PATH, spelled with the absolute one (JSON, which YAML reads back exactly); any other
    text as it is (a malformed one too: its own validation reports it)."""
    try:
        key, value = parse_override(text)
    except ScenarioError:
        return text
    if key == "arena.map" and _relative(value):
        value = _absolute(value, folder)
    elif key == "arena" and isinstance(value, dict) and _relative(value.get("map")):
        value = {**value, "map": _absolute(value["map"], folder)}
    else:
        return text
    return f"{key}={json.dumps(value)}"


def _check_lengths(data: dict, file: str | None, lines: dict, overridden: dict) -> None:
    """Refuse over-long obstacle and position lists before validating each item (a
    4 MiB file holds 80,000 obstacles, which pydantic would validate one by one)."""
    robots = data.get("robots")
    checks = [(("obstacles",), data.get("obstacles"), MAX_OBSTACLE_SHAPES)]
    groups = [((), robots)] if isinstance(robots, dict) else \
        list(enumerate(robots)) if isinstance(robots, list) else []
    if isinstance(robots, list):
        checks.append((("robots",), robots, MAX_GROUPS))
        groups = [((k,), g) for k, g in groups]
    for at, group in groups:
        formation = group.get("formation") if isinstance(group, dict) else None
        checks.append((("robots", *at, "formation", "positions"),
                       formation.get("positions") if isinstance(formation, dict) else None,
                       MAX_ROBOTS))
    for path, value, most in checks:
        if isinstance(value, list) and len(value) > most:
            key = ".".join(str(p) for p in path)
            over = _override_for(key, overridden)
            raise ScenarioError(f"{len(value):,} items; at most {most:,}",
                                file=f"{OVERRIDE} {over}" if over else file,
                                line=None if over else lines.get(path), key=key)


def read_yaml_file(path: str | os.PathLike) -> tuple[str, Any, dict]:
    """Text, data and line map of a YAML file, or of the built-in scenario of that name
    (:mod:`swarmphys.spec.catalog`); file and YAML errors as :class:`ScenarioError`."""
    path = resolve(path)
    file = str(path)
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)
        if len(raw) > MAX_FILE_BYTES:
            raise ScenarioError(f"larger than {MAX_FILE_BYTES // 2**20} MiB, the most a "
                                f"scenario may be; stopped reading", file=file)
        text = raw.decode("utf-8")
    except FileNotFoundError:
        raise ScenarioError("file not found", file=file) from None
    except IsADirectoryError:
        raise ScenarioError("is a directory, expected a YAML file", file=file) from None
    except UnicodeDecodeError as e:
        raise ScenarioError(f"not UTF-8 text ({e.reason} at byte {e.start})", file=file) from None
    except OSError as e:
        raise ScenarioError(f"cannot read: {e.strerror}", file=file) from None
    if not text.strip():
        raise ScenarioError("the file is empty", file=file)
    if not text.endswith(("\n", "\r")):
        last = text.splitlines()[-1]
        raise ScenarioError(
            f"the file does not end with a newline, so it may be cut short (last line "
            f"{_describe(last)}); if it is complete, end it with a newline",
            file=file, line=text.count("\n") + 1)
    data, lines = _parse_yaml(text, file)
    if data is None:
        raise ScenarioError("the file has no scenario keys (only comments or an empty "
                            "document)", file=file)
    return text, data, lines


def load_scenario(path: str | os.PathLike, overrides: list[str] = (),
                  seed: int | None = None) -> Scenario:
    """Read, override and validate a scenario file or a built-in scenario.

    Args:
        path: the YAML file, or the name of a built-in scenario (``"square9"``,
            ``"paper/square9"``; ``swarmphys scenarios`` lists them). An existing
            file of that name wins.
        overrides: ``KEY=VALUE`` texts as ``--set`` takes them, applied in order.
        seed: replaces the scenario's ``seed``.

    Returns:
        The validated, immutable scenario.

    Raises:
        ScenarioError: the file is neither a file nor a built-in, cannot be read,
            is larger than 4 MiB, is not YAML, or is not a valid scenario; the
            message names file, line and key.

    Examples:
        ```python
        sc = load_scenario("square9", ["max_steps=500"], seed=2)
        ```
    """
    _, data, lines = read_yaml_file(path)
    return scenario_from_data(data, file=str(path), lines=lines, overrides=overrides, seed=seed)
