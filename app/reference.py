"""The generated reference (``docs/scenario-reference.md``): every scenario block, then every state type."""

from __future__ import annotations

from mcret.scenario.reference import markdown as scenario_markdown
from mcret.states.reference import state_types


def markdown() -> str:
    """The whole reference as Markdown."""
    return "\n".join([scenario_markdown(), *state_types()])
