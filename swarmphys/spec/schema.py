"""JSON Schema of the scenario format, for editors with a YAML language server.

The ``behaviors`` section is built from the behavior registry, so a behavior
registered from Python before calling :func:`scenario_json_schema` appears too.
"""

from __future__ import annotations

from typing import Any

from .behaviors import registered_behaviors
from .scenario import Scenario

SCHEMA_ID = "https://swarmphys.invalid/scenario.schema.json"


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
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["$id"] = SCHEMA_ID
    schema["title"] = "swarmphys scenario"
    # for an editor's hover, not the class's API docstring (pydantic's default)
    schema["description"] = ("A swarmphys scenario: every key, its default and its unit are in "
                             "docs/reference/scenario-format.md.")
    return schema
