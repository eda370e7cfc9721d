"""Generate the scenario field reference (Markdown) from the pydantic models, so it cannot drift."""

from __future__ import annotations

import inspect
import re
import types
import typing
from typing import Any

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from mcret.scenario.schema import Scenario


def _type_name(annotation: Any) -> str:
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin is typing.Annotated:
        return _type_name(args[0])
    if origin in (typing.Union, types.UnionType):
        return " | ".join(_type_name(a) for a in args)
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in args)
    if origin in (list, tuple):
        inner = ", ".join(_type_name(a) for a in args if a is not Ellipsis)
        return f"{origin.__name__}[{inner}]"
    if origin is dict:
        return f"dict[{_type_name(args[0])}, {_type_name(args[1])}]"
    if annotation is type(None):
        return "null"
    return getattr(annotation, "__name__", str(annotation))


def _models(annotation: Any) -> list[type[BaseModel]]:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    out: list[type[BaseModel]] = []
    for arg in typing.get_args(annotation):
        out += _models(arg)
    return out


def _attribute_docs(model: type[BaseModel]) -> dict[str, str]:
    """``Attributes:`` entries of a Google-style class docstring."""
    doc = inspect.getdoc(model) or ""
    if "Attributes:" not in doc:
        return {}
    out: dict[str, str] = {}
    key = None
    for line in doc.split("Attributes:", 1)[1].splitlines():
        m = re.match(r"\s{4}([\w, ]+):\s*(.*)", line)
        if m:
            keys = [k.strip() for k in m.group(1).split(",")]
            for k in keys:
                out[k] = m.group(2)
            key = keys
        elif key and line.startswith("        "):
            for k in key:
                out[k] += " " + line.strip()
    return out


def markdown() -> str:
    """The reference of every scenario block, one table per model."""
    seen: list[type[BaseModel]] = []
    queue: list[type[BaseModel]] = [Scenario]
    while queue:
        model = queue.pop(0)
        if model in seen:
            continue
        seen.append(model)
        for field in model.model_fields.values():
            queue += [m for m in _models(field.annotation) if m not in seen]
    lines = ["# Scenario field reference", "",
             "Generated from the schema by `mcret schema --markdown`; do not edit by hand. Every block",
             "rejects unknown keys. See `scenarios.md` for the authoring guide.", ""]
    lines += model_tables(seen)
    return "\n".join(lines)


def model_tables(models: list[type[BaseModel]], heading: str = "##") -> list[str]:
    """One field table per model."""
    lines: list[str] = []
    for model in models:
        summary = (inspect.getdoc(model) or "").split("\n\n")[0].replace("\n", " ")
        lines += [f"{heading} {model.__name__}", "", summary, "", "| field | type | default | meaning |",
                  "|---|---|---|---|"]
        attrs = _attribute_docs(model)
        for name, field in model.model_fields.items():
            if field.is_required():
                default = "required"
            elif field.default_factory is not None:
                default = "`" + repr(field.default_factory()).replace("|", "\\|") + "`"  # type: ignore[call-arg]
            elif field.default is PydanticUndefined:
                default = ""
            elif isinstance(field.default, BaseModel):
                default = "see below"
            else:
                default = f"`{field.default!r}`"
            meaning = field.description or attrs.get(name, "")
            type_name = _type_name(field.annotation).replace("|", "\\|")
            lines.append(f"| `{name}` | {type_name} | {default} | {meaning.replace('|', '/')} |")
        lines.append("")
    return lines
