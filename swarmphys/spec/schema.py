"""JSON Schema of the scenario format, for editors with a YAML language server.

The ``behaviors`` section is built from the behavior registry, each group's sensor
sections (``robots.<name>``) from the sensor registry and ``robots.drive`` from the
drive registry, so a behavior, sensor or drive registered from Python before calling
:func:`scenario_json_schema` appears too.
"""

from __future__ import annotations

import inspect
import re
from typing import Any

from .behaviors import registered_behaviors
from .drives import registered_drives
from .scenario import Scenario
from .sensors import registered_sensors

SCHEMA_ID = "https://swarmphys.invalid/scenario.schema.json"

_ROLE = re.compile(r":(?:py:)?(?:mod|data|func|class|meth|attr|exc|obj|const):`(~?)([^`<]*?)"
                   r"(?:\s*<([^`>]*)>)?`")


def plain_markdown(text: str) -> str:
    """Docstring text with Sphinx roles (``:mod:`a.b```, ``:class:`~a.B```) as Markdown
    code spans, the way Sphinx shows them (``~``: the last name only). The docstrings
    keep the roles a reader of the source knows; the schema's tooltips and the API
    pages (through ``scripts/griffe_roles.py``) show this."""

    def span(m: re.Match) -> str:
        tilde, name, target = m.groups()
        if target is not None:  # :role:`title <target>`
            return f"`{name.strip()}`"
        return f"`{name.rsplit('.', 1)[-1] if tilde else name}`"

    return _ROLE.sub(span, text)


def _plain_descriptions(node: Any) -> Any:
    if isinstance(node, dict):
        return {k: plain_markdown(v) if k == "description" and isinstance(v, str)
                else _plain_descriptions(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_plain_descriptions(v) for v in node]
    return node


def scenario_json_schema() -> dict[str, Any]:
    schema = Scenario.model_json_schema()
    defs = schema.setdefault("$defs", {})
    props = {}
    for name, entry in sorted(registered_behaviors().items()):
        sub = entry.params.model_json_schema()
        for k, v in sub.pop("$defs", {}).items():
            defs[k] = v
        sub["additionalProperties"] = False
        props[name] = sub
    schema["properties"]["behaviors"] = {
        "type": "object",
        "description": "Behavior name → parameters; V = Σ weight · V_b (eq. 1).",
        "properties": props,
        "additionalProperties": False,
    }
    robots = defs["Robots"]
    for name, entry in sorted(registered_sensors().items()):
        sub = entry.params.model_json_schema()
        for k, v in sub.pop("$defs", {}).items():
            defs[k] = v
        sub["additionalProperties"] = False
        sub["description"] = plain_markdown(
            (inspect.getdoc(entry.cls) or "").split("\n\n")[0]) or f"The {name} sensor."
        robots["properties"][name] = sub
    robots["additionalProperties"] = False   # keys beyond the fields: registered sensors only
    drive = robots["properties"]["drive"]
    for name, entry in sorted(registered_drives().items()):
        sub = entry.params.model_json_schema()
        for k, v in sub.pop("$defs", {}).items():
            defs[k] = v
        sub["properties"]["type"] = {"const": name, "type": "string", "title": "Type"}
        defs[entry.params.__name__] = sub
        drive["oneOf"].append({"$ref": f"#/$defs/{entry.params.__name__}"})
        drive["discriminator"]["mapping"][name] = f"#/$defs/{entry.params.__name__}"
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["$id"] = SCHEMA_ID
    schema["title"] = "swarmphys scenario"
    # for an editor's hover, not the class's API docstring (pydantic's default)
    schema["description"] = ("A swarmphys scenario: every key, its default and its unit are in "
                             "docs/reference/scenario-format.md.")
    return _plain_descriptions(schema)
