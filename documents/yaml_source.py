"""YAML files with source positions, validated by pydantic models into clear, all-at-once errors.

Every error names the file, line and column, the dotted path of the field, what was expected and, for a
misspelt key, the closest valid names. Used for robot modules and scenario files alike.
"""

from __future__ import annotations

import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from mcret.errors import InputError, closest_names

M = TypeVar("M", bound=BaseModel)
Loc = tuple[str | int, ...]


@dataclass(frozen=True)
class Position:
    """A 1-based line and column in a source file."""

    line: int
    column: int


@dataclass
class Document:
    """Parsed YAML data with the source position of every key and value.

    Attributes:
        path: the file it was read from.
        data: plain Python data (dicts, lists, scalars).
        positions: position of each value by its path (tuple of keys / indices).
        key_positions: position of each mapping key by the path of its value.
    """

    path: Path
    data: Any
    positions: dict[Loc, Position]
    key_positions: dict[Loc, Position]

    def where(self, loc: Loc, *, key: bool = False) -> Position | None:
        """Position of the deepest known prefix of ``loc`` (the key itself when ``key``)."""
        for cut in range(len(loc), -1, -1):
            prefix = tuple(loc[:cut])
            if key and prefix in self.key_positions:
                return self.key_positions[prefix]
            if prefix in self.positions:
                return self.positions[prefix]
        return None


def _pos(node: yaml.Node) -> Position:
    return Position(node.start_mark.line + 1, node.start_mark.column + 1)


class _Builder:
    def __init__(self) -> None:
        self.positions: dict[Loc, Position] = {}
        self.key_positions: dict[Loc, Position] = {}
        self._scalar = yaml.SafeLoader("")

    def build(self, node: yaml.Node, loc: Loc) -> Any:
        self.positions[loc] = _pos(node)
        if isinstance(node, yaml.MappingNode):
            out: dict[Any, Any] = {}
            for key_node, value_node in node.value:
                key = self.build(key_node, (*loc, "<key>"))
                self.positions.pop((*loc, "<key>"), None)
                if key == "<<":
                    raise InputError(f"line {_pos(key_node).line}: YAML merge keys are not supported")
                sub = (*loc, key)
                if key in out:
                    p = _pos(key_node)
                    raise InputError(f"{p.line}:{p.column}: duplicate key {key!r}")
                self.key_positions[sub] = _pos(key_node)
                out[key] = self.build(value_node, sub)
            return out
        if isinstance(node, yaml.SequenceNode):
            return [self.build(child, (*loc, i)) for i, child in enumerate(node.value)]
        return self._scalar.construct_object(node, deep=True)


def load_document(path: str | Path) -> Document:
    """Read a YAML file, keeping the position of every node.

    Raises:
        InputError: the file is missing, unreadable, or not valid YAML (with line and column).
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{p}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: cannot read: {exc}") from None
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.reader.ReaderError as exc:  # a character YAML does not allow (a NUL byte, a control code)
        line = text.count("\n", 0, exc.position) + 1
        column = exc.position - (text.rfind("\n", 0, exc.position) + 1) + 1
        raise InputError(f"{p}:{line}:{column}: invalid YAML: character {exc.character:#06x} is not allowed in a "
                         "YAML file (is this a binary or a motion file?)") from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f"{mark.line + 1}:{mark.column + 1}" if mark is not None else "1:1"
        context = ""
        if exc.context and exc.context_mark is not None:
            cm = exc.context_mark
            context = f" ({exc.context} started at {cm.line + 1}:{cm.column + 1})"
        raise InputError(f"{p}:{where}: invalid YAML: {exc.problem}{context}") from None
    if node is None:
        raise InputError(f"{p}:1:1: the file is empty")
    builder = _Builder()
    try:
        data = builder.build(node, ())
    except InputError as exc:
        raise InputError(f"{p}:{exc}") from None
    return Document(p, data, builder.positions, builder.key_positions)


def _model_at(model: type[BaseModel], loc: Loc) -> type[BaseModel] | None:
    """The pydantic model class that owns the field at ``loc`` (for key suggestions), if any."""
    current: Any = model
    for part in loc:
        if isinstance(current, type) and issubclass(current, BaseModel):
            field = current.model_fields.get(str(part))
            if field is None:
                return None
            current = field.annotation
        else:
            args = [a for a in typing.get_args(current) if a is not type(None)]
            origin = typing.get_origin(current)
            if origin in (list, tuple) and args:
                current = args[0]
            elif origin is dict and len(args) == 2:
                current = args[1]
            elif len(args) >= 1:
                models = [a for a in args if isinstance(a, type) and issubclass(a, BaseModel)]
                if len(models) != 1:
                    return None
                current = models[0]
                field = current.model_fields.get(str(part))
                if field is None:
                    return None
                current = field.annotation
            else:
                return None
        while True:  # unwrap Optional[...] / Annotated[...]
            args = [a for a in typing.get_args(current) if a is not type(None)]
            if typing.get_origin(current) in (typing.Union, typing.Annotated) and len(args) == 1:
                current = args[0]
                continue
            if typing.get_origin(current) is typing.Annotated:
                current = typing.get_args(current)[0]
                continue
            break
    if isinstance(current, type) and issubclass(current, BaseModel):
        return current
    models = [a for a in typing.get_args(current) if isinstance(a, type) and issubclass(a, BaseModel)]
    return models[0] if len(models) == 1 else None  # a model-or-name union (``gains: Gains | str``): the model


_SCALAR_TAGS = {"str", "int", "float", "bool"}


def _union_noise(errors: list[Any]) -> set[int]:
    """Errors of a union's scalar branch (``gains.str``: "should be a valid string") given for a mapping or
    list that another branch of the same union explains better: left out of the messages."""
    noisy: set[int] = set()
    for i, err in enumerate(errors):
        loc = tuple(err["loc"])
        if loc and str(loc[-1]) in _SCALAR_TAGS and isinstance(err.get("input"), dict | list):
            prefix = loc[:-1]
            if any(j != i and tuple(other["loc"])[:len(prefix)] == prefix for j, other in enumerate(errors)):
                noisy.add(i)
    return noisy


def format_location(loc: Loc) -> str:
    """``("links", "right_hand", "gains", 0)`` → ``links.right_hand.gains[0]``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "<root>"


def _data_path(data: Any, loc: tuple[Any, ...]) -> Loc:
    """``loc`` without the parts pydantic adds that are not in the data (tagged-union and type tags)."""
    out: list[str | int] = []
    current = data
    for i, part in enumerate(loc):
        in_dict = isinstance(current, dict) and part in current
        in_list = isinstance(current, list) and isinstance(part, int) and part < len(current)
        if in_dict or in_list:
            out.append(part)
            current = current[part]
        elif i == len(loc) - 1:
            out.append(part)  # a missing or unknown key: keep it, it is the subject of the message
    return tuple(out)


def validation_messages(doc: Document, model: type[BaseModel], exc: ValidationError) -> list[str]:
    """One ``file:line:col: path: message`` string per pydantic error."""
    messages: list[str] = []
    errors = exc.errors(include_url=False)
    noise = _union_noise(errors)
    for k, err in enumerate(errors):
        if k in noise:
            continue
        loc = _data_path(doc.data, tuple(err["loc"]))
        kind = err["type"]
        msg = err["msg"]
        if kind == "extra_forbidden":
            owner = _model_at(model, loc[:-1])
            valid = list(owner.model_fields) if owner else []
            near = closest_names(str(loc[-1]), valid)
            msg = f"unknown field {loc[-1]!r}"
            msg += f"; closest valid names: {', '.join(near)}" if near else f"; valid fields: {', '.join(valid)}"
            pos = doc.where(loc, key=True)
        elif kind == "missing":
            pos = doc.where(loc[:-1])
            msg = f"missing required field {loc[-1]!r}"
        else:
            pos = doc.where(loc)
            if "input" in err and not isinstance(err["input"], dict | list):
                msg += f" (got {err['input']!r})"
        where = f"{pos.line}:{pos.column}" if pos else "1:1"
        messages.append(f"{doc.path}:{where}: {format_location(loc)}: {msg}")
    return messages


def parse(model: type[M], doc: Document) -> M:
    """Validate a document against a pydantic model.

    Raises:
        InputError: every validation error at once, each with file:line:col and the dotted path.
    """
    try:
        return model.model_validate(doc.data)
    except ValidationError as exc:
        raise InputError("\n".join(validation_messages(doc, model, exc))) from None


def load(model: type[M], path: str | Path) -> M:
    """Read a YAML file and validate it against ``model`` (errors as in :func:`parse`)."""
    return parse(model, load_document(path))
