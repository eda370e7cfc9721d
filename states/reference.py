"""The state types' section of the generated reference: each built-in type's summary, outputs and parameters."""

from __future__ import annotations

import inspect

from mcret.scenario.reference import model_tables
from mcret.states.registry import BUILTIN, state_type


def state_types() -> list[str]:
    """A section per built-in state type: what it does, its outputs and its parameters."""
    lines = ["# State types", "",
             "A `states:` entry is `{base: <type>, <parameters>}`; these are the built-in types (plugins add theirs",
             "through the `mcret.states` entry points, see `states.md`).", ""]
    for name in BUILTIN:
        cls = state_type(name)
        summary = (inspect.getdoc(cls) or "").split("\n\n")[0].replace("\n", " ")
        outputs = ", ".join(f"`{o}`" for o in cls.outputs) or "none (terminal)"
        lines += [f"## {name}", "", summary, "", f"Outputs: {outputs}.", ""]
        if cls.Params is not None:
            lines += model_tables([cls.Params], heading="###")
        else:
            lines += ["No parameters.", ""]
    return lines
