"""A griffe extension for the API pages (mkdocs.yml): docstrings' Sphinx roles
(``:mod:`a.b```) become Markdown code spans, by the rule the JSON Schema's tooltips use
(:func:`swarmphys.spec.schema.plain_markdown`), so no raw ``:role:`` reaches the HTML."""

from __future__ import annotations

import griffe

from swarmphys.spec.schema import plain_markdown


class SphinxRoles(griffe.Extension):
    def on_instance(self, *, obj: griffe.Object, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = plain_markdown(obj.docstring.value)
