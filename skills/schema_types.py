"""Reading pydantic annotations: a model's fields, a union's members, and what a type accepts
in words (``"an integer >= 1"``, ``"a non-empty list, each one of x, y"``), for the messages of
:mod:`skills.schema`."""

from __future__ import annotations

import enum
import types
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import (
    Annotated,
    Any,
    Literal,
    NotRequired,
    Required,
    Union,
    get_args,
    get_origin,
)

import annotated_types
from pydantic import BaseModel, Discriminator, Tag
from pydantic.fields import FieldInfo
from typing_extensions import get_type_hints, is_typeddict

_BASE_TYPES: dict[Any, str] = {
    bool: "true or false",
    int: "an integer",
    float: "a number",
    str: "a string",
    Path: "a path",
    datetime: "a date and time",
    Any: "any value",
}
_BOUNDS: tuple[tuple[type, str, str], ...] = (
    (annotated_types.Gt, "gt", ">"),
    (annotated_types.Ge, "ge", ">="),
    (annotated_types.Lt, "lt", "<"),
    (annotated_types.Le, "le", "<="),
)
Fields = dict[str, tuple[Any, tuple[Any, ...]]]
"""A model's fields by their names in the file: (annotation, constraints)."""


@dataclass(frozen=True)
class Accepts:
    """Field metadata: what the field accepts, in words, where its type cannot say it."""

    text: str


def describe(annotation: Any, metadata: Sequence[Any] = ()) -> str:
    """What a field of type ``annotation`` with constraints ``metadata`` accepts, in words."""
    tp, meta = unwrap(annotation, metadata)
    for item in meta:
        if isinstance(item, Accepts):
            return item.text
    if tp is type(None):
        return "null"
    if is_union(tp):
        members = [m for m in get_args(tp) if m is not type(None)]
        key = discriminator(meta)
        if isinstance(key, str):
            text = f"a mapping whose {key} is one of {listed(tags(members, key))}"
        elif len(members) == 1:
            text = describe(members[0], meta)
        else:
            text = " or ".join(_grouped(describe(m)) for m in members)
        if len(members) == len(get_args(tp)):
            return text
        return text + (", or null" if "," in text else " or null")
    origin = get_origin(tp)
    values = choices(tp)
    if values is not None:
        return repr(values[0]) if len(values) == 1 else f"one of {listed(values)}"
    fields = fields_of(tp)
    if fields is not None:
        return f"a mapping with fields {', '.join(fields)}"
    if origin in (list, tuple):
        args = get_args(tp)
        item = args[0] if args else Any
        text = _sized_list(meta)
        return text if item is Any else f"{text}, each {describe(item)}"
    if origin is dict:
        args = get_args(tp)
        return "a mapping" if not args or args[1] is Any else f"a mapping, each {describe(args[1])}"
    text = _BASE_TYPES.get(tp, getattr(tp, "__name__", str(tp)))
    if tp is float and any(getattr(m, "allow_inf_nan", True) is False for m in meta):
        text = "a finite number"
    if tp is str and any(isinstance(m, annotated_types.MinLen) and m.min_length >= 1 for m in meta):
        text = "a non-empty string"
    return text + _bounds(meta)


def choices(tp: Any) -> tuple[Any, ...] | None:
    """The values a ``Literal`` or an enum (its members' values) accepts; None for other types."""
    if get_origin(tp) is Literal:
        return get_args(tp)
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        return tuple(member.value for member in tp)
    return None


def unwrap(annotation: Any, metadata: Sequence[Any] = ()) -> tuple[Any, tuple[Any, ...]]:
    """The bare type of ``annotation`` and its constraints (``Annotated`` and ``Field`` read)."""
    tp = annotation
    found = list(metadata)
    while get_origin(tp) is Annotated:
        tp, *extra = get_args(tp)
        found.extend(extra)
    flat: list[Any] = []
    for item in found:
        if isinstance(item, FieldInfo):
            flat.extend(item.metadata)
            if item.discriminator is not None:
                flat.append(Discriminator(item.discriminator))
        else:
            flat.append(item)
    return tp, tuple(flat)


def fields_of(tp: Any) -> Fields | None:
    """The fields (by their names in the file) of a model or TypedDict; None for other types."""
    if is_typeddict(tp):
        hints = get_type_hints(tp, include_extras=True).items()
        return {name: (_required_or_not(hint), ()) for name, hint in hints}
    if not (isinstance(tp, type) and issubclass(tp, BaseModel)):
        return None
    fields: Fields = {}
    for name, info in tp.model_fields.items():
        meta = list(info.metadata)
        if info.discriminator is not None:
            meta.append(Discriminator(info.discriminator))
        fields[info.alias or name] = (info.annotation, tuple(meta))
    return fields


def _required_or_not(hint: Any) -> Any:
    """A TypedDict key's type without its ``Required`` or ``NotRequired`` mark."""
    while get_origin(hint) in (Required, NotRequired):
        hint = get_args(hint)[0]
    return hint


def is_union(tp: Any) -> bool:
    """Whether the type ``tp`` is a union (``X | Y`` or ``Union[X, Y]``)."""
    return get_origin(tp) in (Union, types.UnionType)


def non_null(annotation: Any, metadata: Sequence[Any] = ()) -> tuple[Any, tuple[Any, ...]]:
    """The bare type and constraints of ``X`` for ``X | None``; of other types as they are."""
    tp, meta = unwrap(annotation, metadata)
    if is_union(tp):
        members = [m for m in get_args(tp) if m is not type(None)]
        if len(members) == 1:
            return unwrap(members[0], meta)
    return tp, meta


def discriminator(metadata: Sequence[Any]) -> Any:
    """The field name or function that picks a union's member (None: no discriminator)."""
    for item in metadata:
        if isinstance(item, Discriminator):
            return item.discriminator
    return None


def union_member(union: Any, metadata: Sequence[Any], tag: Any) -> Any:
    """The member of a discriminated union that ``tag`` (a loc segment) names, else None."""
    key = discriminator(metadata)
    for member in get_args(union):
        inner, meta = unwrap(member)
        if isinstance(key, str) and tag in tags([inner], key):
            return member
        if key is not None and any(isinstance(m, Tag) and m.tag == tag for m in meta):
            return member
    return None


def tags(members: Sequence[Any], key: str) -> list[Any]:
    """The values of the discriminating field ``key`` of a union's models."""
    tags: list[Any] = []
    for member in members:
        fields = fields_of(unwrap(member)[0]) or {}
        annotation = fields.get(key, (None, ()))[0]
        tags.extend(get_args(annotation) if get_origin(annotation) is Literal else ())
    return tags


def _sized_list(metadata: Sequence[Any]) -> str:
    low = max((m.min_length for m in metadata if isinstance(m, annotated_types.MinLen)), default=0)
    high = min(
        (m.max_length for m in metadata if isinstance(m, annotated_types.MaxLen)), default=None
    )
    if high is None:
        return "a non-empty list" if low == 1 else f"a list of {low}+ items" if low else "a list"
    return f"a list of {high} items" if low == high else f"a list of {low} to {high} items"


def _bounds(metadata: Sequence[Any]) -> str:
    parts = [
        f"{symbol} {_number(getattr(item, attribute))}"
        for item in metadata
        for cls, attribute, symbol in _BOUNDS
        if isinstance(item, cls)
    ]
    return (" " + " and ".join(parts)) if parts else ""


def _number(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _grouped(text: str) -> str:
    """``text`` in parentheses where it holds a comma (a member of an ``or``)."""
    return f"({text})" if "," in text else text


def listed(values: Sequence[Any]) -> str:
    """``values`` as a comma-separated list for a message."""
    return ", ".join(str(v) for v in values)
