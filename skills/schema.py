"""Declarative file schemas (pydantic) and their errors in the project's terms.

A file format is a :class:`StrictModel` subclass: unknown fields are refused, values are not
coerced (an integer field takes no ``5.0`` and no ``true``, a number field takes integers),
``kind`` and ``version`` are ``Literal`` fields, ranges are ``Field(gt=..., ge=...)`` bounds.
:func:`validate` turns a :class:`pydantic.ValidationError` into one of the project's exceptions
whose message names the file, the field (a dotted path such as ``budget.timesteps`` or
``root.children[0].attempts``), the value given and what is accepted, one problem a line::

    run.yaml: unknown field 'budget.steps'; accepted: timesteps, wall_clock_s
    run.yaml: field 'kind' is 'dmp', expected 'training'
    run.yaml: field 'algorithm' is 'dqn'; accepted: ppo, sac
    run.yaml: field 'budget.timesteps' must be an integer >= 1, got -5
    run.yaml: missing field 'budget' (expected a mapping with fields timesteps, wall_clock_s)

What is accepted is read from the field's type and bounds; :class:`Accepts` metadata states it
where the type cannot (``Annotated[str, AfterValidator(...), Accepts("an ISO-8601 time")]``).
A validator that merely rejects a value raises a plain ``ValueError`` (the message then says
what the field accepts); a rule that explains itself raises one of the project's exceptions
(a ``ValueError`` subclass), which :func:`validate` raises again with the file and the field.
"""

from __future__ import annotations

import types
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import (
    Annotated,
    Any,
    Literal,
    TypeVar,
    Union,
    get_args,
    get_origin,
)

import annotated_types
from pydantic import BaseModel, BeforeValidator, ConfigDict, Discriminator, Tag, ValidationError
from pydantic.fields import FieldInfo
from typing_extensions import get_type_hints, is_typeddict

ModelT = TypeVar("ModelT", bound=BaseModel)

MAX_SHOWN_VALUE = 80
"""The longest repr of a value an error message shows (characters); longer ones are cut."""

_VALUE_ERRORS = frozenset(
    {
        "greater_than",
        "greater_than_equal",
        "less_than",
        "less_than_equal",
        "finite_number",
        "multiple_of",
        "literal_error",
        "union_tag_invalid",
        "string_too_short",
        "string_too_long",
        "string_pattern_mismatch",
        "value_error",
    }
)
"""Pydantic error types of a value of the right type but out of what is accepted."""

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
_ABSENT = object()


STRICT = ConfigDict(extra="forbid", strict=True)
"""The config of every schema: unknown fields are errors, values are not coerced. A
``TypedDict`` section (keyword arguments passed on as given) takes it with
``@pydantic.with_config(STRICT)``."""


class StrictModel(BaseModel):
    """Base of every file schema (see :data:`STRICT`).

    Subclasses that describe an immutable config add ``frozen=True`` to their class line.
    """

    model_config = STRICT


@dataclass(frozen=True)
class Accepts:
    """Field metadata: what the field accepts, in words, where its type cannot say it."""

    text: str


def _path(value: object) -> Path:
    if isinstance(value, Path):
        return value
    if isinstance(value, str) and value:
        return Path(value)
    raise ValueError("not a non-empty string")


PathText = Annotated[Path, BeforeValidator(_path), Accepts("a non-empty path")]
"""A file or folder path, given as a non-empty string."""


@dataclass(frozen=True)
class Issue:
    """One problem of a file.

    Attributes:
        path: the field, dotted (``""``: the whole file).
        kind: ``"unknown"`` (a field the format lacks), ``"missing"``, ``"type"`` (wrong type
            or length) or ``"value"`` (out of range, not among the accepted values, or refused
            by a rule).
        message: the problem, naming the field, the value and what is accepted (no file name).
        cause: the project exception a rule raised, if one did.
    """

    path: str
    kind: Literal["unknown", "missing", "type", "value"]
    message: str
    cause: Exception | None = None


ErrorChoice = type[Exception] | Callable[[Issue], type[Exception]]
"""The exception class of a failed validation, or a function choosing it from the first issue."""


def validate(
    model: type[ModelT], data: object, source: Path | str | None, error: ErrorChoice
) -> ModelT:
    """``data`` (parsed YAML or JSON) validated as ``model``.

    Args:
        model: the file's schema.
        data: the parsed file.
        source: the file, named in every message (None: ``<data>``).
        error: the exception class to raise, or a function of the first issue that chooses it;
            an issue caused by a project exception raises that exception's class instead.

    Raises:
        error: one line per problem, ``"<source>: <issue message>"``.
    """
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        found = issues(model, data, exc)
        first = found[0]
        if first.cause is not None:
            cls = type(first.cause)
        else:
            cls = error if isinstance(error, type) else error(first)
        where = "<data>" if source is None else str(source)
        raise cls("\n".join(f"{where}: {issue.message}" for issue in found)) from exc


def issues(model: type[BaseModel], data: object, exc: ValidationError) -> list[Issue]:
    """The problems of ``exc`` (raised validating ``data`` as ``model``), without repeats and
    without those of a field that follow from a problem inside it (a list too short once its
    bad items are dropped)."""
    found: dict[str, Issue] = {}
    for error in exc.errors():
        issue = _issue(model, data, error)
        found.setdefault(issue.message, issue)
    paths = [issue.path for issue in found.values()]
    return [issue for issue in found.values() if not any(_inside(p, issue.path) for p in paths)]


def describe(annotation: Any, metadata: Sequence[Any] = ()) -> str:
    """What a field of type ``annotation`` with constraints ``metadata`` accepts, in words."""
    tp, meta = _unwrap(annotation, metadata)
    for item in meta:
        if isinstance(item, Accepts):
            return item.text
    if tp is type(None):
        return "null"
    if _is_union(tp):
        members = [m for m in get_args(tp) if m is not type(None)]
        key = _discriminator(meta)
        if isinstance(key, str):
            text = f"a mapping whose {key} is one of {_listed(_tags(members, key))}"
        elif len(members) == 1:
            text = describe(members[0], meta)
        else:
            text = " or ".join(_grouped(describe(m)) for m in members)
        if len(members) == len(get_args(tp)):
            return text
        return text + (", or null" if "," in text else " or null")
    origin = get_origin(tp)
    if origin is Literal:
        values = get_args(tp)
        return repr(values[0]) if len(values) == 1 else f"one of {_listed(values)}"
    fields = _fields(tp)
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


@dataclass(frozen=True)
class _Spot:
    """Where an error points: the user's path, the type there and the value given."""

    path: str
    annotation: Any
    metadata: tuple[Any, ...]
    parent: Any
    value: Any
    union: bool = False
    key: bool = False


def _issue(model: type[BaseModel], data: object, error: Mapping[str, Any]) -> Issue:
    spot = _locate(model, data, tuple(error["loc"]))
    kind: str = error["type"]
    value = spot.value if spot.value is not _ABSENT else error.get("input")
    subject = f"field {spot.path!r}" if spot.path else "the file"
    if spot.key:
        subject = f"a key of field {spot.path!r}"
    wrong = f"{subject} must be {describe(spot.annotation, spot.metadata)}, got {_shown(value)}"
    if spot.union:
        return Issue(spot.path, "type", wrong)
    if kind == "extra_forbidden":
        accepted = ", ".join(_fields(spot.parent) or ())
        return Issue(spot.path, "unknown", f"unknown field {spot.path!r}; accepted: {accepted}")
    if kind == "missing":
        expected = describe(spot.annotation, spot.metadata)
        return Issue(spot.path, "missing", f"missing field {spot.path!r} (expected {expected})")
    key = _discriminator(spot.metadata)
    if kind in ("union_tag_invalid", "union_tag_not_found") and isinstance(key, str):
        path = f"{spot.path}.{key}" if spot.path else key
        tags = _listed(_tags(get_args(_non_null(spot.annotation)), key))
        if kind == "union_tag_not_found":
            return Issue(path, "missing", f"missing field {path!r} (expected one of {tags})")
        tag = error["ctx"]["tag"]
        return Issue(path, "value", f"field {path!r} is {tag!r}; accepted: {tags}")
    literal = _non_null(spot.annotation)
    if kind == "literal_error" and get_origin(literal) is Literal:
        values = get_args(literal)
        if len(values) == 1:
            return Issue(spot.path, "value", f"{subject} is {value!r}, expected {values[0]!r}")
        return Issue(spot.path, "value", f"{subject} is {value!r}; accepted: {_listed(values)}")
    cause = (error.get("ctx") or {}).get("error")
    if kind == "value_error" and isinstance(cause, ValueError) and type(cause) is not ValueError:
        message = f"{subject} {cause}" if spot.path else str(cause)
        return Issue(spot.path, "value", message, cause)
    return Issue(spot.path, "value" if kind in _VALUE_ERRORS else "type", wrong)


def _locate(model: type[BaseModel], data: object, loc: tuple[Any, ...]) -> _Spot:
    """Follow ``loc`` through the schema and the data; union tags are not part of the path.

    An error at the root of a union member (the loc ends with its tag) points at the union.
    """
    tp: Any = model
    meta: tuple[Any, ...] = ()
    parent: Any = None
    value: Any = data
    path = ""
    index = 0
    while index < len(loc):
        segment = loc[index]
        tp, meta = _unwrap(tp, meta)
        nav = _non_null(tp)
        if _is_union(nav):
            member = _member(nav, meta, segment)
            if member is None or index == len(loc) - 1:
                return _Spot(path, tp, meta, parent, value, union=member is None)
            tp, meta = member, ()
            index += 1
            continue
        fields = _fields(nav)
        origin = get_origin(nav)
        args = get_args(nav) or (Any, Any)
        parent = nav
        if origin is dict and index + 1 < len(loc) and loc[index + 1] == "[key]":
            return _Spot(path, args[0], (), parent, segment, key=True)
        path = f"{path}[{segment}]" if origin in (list, tuple) else _join(path, segment)
        value = _child(value, segment)
        if fields is not None:
            tp, meta = fields.get(segment, (None, ()))
        elif origin in (list, tuple, dict):
            tp, meta = (args[1] if origin is dict else args[0]), ()
        else:
            tp, meta = None, ()
        index += 1
    return _Spot(path, tp, meta, parent, value)


def _inside(path: str, outer: str) -> bool:
    """Whether the field ``path`` lies inside the field ``outer``."""
    if not outer:
        return bool(path)
    return path.startswith((f"{outer}.", f"{outer}["))


def _join(path: str, segment: Any) -> str:
    return f"{path}.{segment}" if path else str(segment)


def _child(value: Any, segment: Any) -> Any:
    if isinstance(value, Mapping):
        return value.get(segment, _ABSENT)
    if isinstance(value, Sequence) and isinstance(segment, int) and 0 <= segment < len(value):
        return value[segment]
    return _ABSENT


def _unwrap(annotation: Any, metadata: Sequence[Any] = ()) -> tuple[Any, tuple[Any, ...]]:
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


def _fields(tp: Any) -> dict[str, tuple[Any, tuple[Any, ...]]] | None:
    """The fields (by their names in the file) of a model or TypedDict; None for other types."""
    if is_typeddict(tp):
        return {name: (hint, ()) for name, hint in get_type_hints(tp, include_extras=True).items()}
    if not (isinstance(tp, type) and issubclass(tp, BaseModel)):
        return None
    fields: dict[str, tuple[Any, tuple[Any, ...]]] = {}
    for name, info in tp.model_fields.items():
        meta = list(info.metadata)
        if info.discriminator is not None:
            meta.append(Discriminator(info.discriminator))
        fields[info.alias or name] = (info.annotation, tuple(meta))
    return fields


def _is_union(tp: Any) -> bool:
    return get_origin(tp) in (Union, types.UnionType)


def _non_null(tp: Any) -> Any:
    """``X`` for ``X | None``; other types as they are."""
    tp, _ = _unwrap(tp)
    if _is_union(tp):
        members = [m for m in get_args(tp) if m is not type(None)]
        if len(members) == 1:
            return members[0]
    return tp


def _discriminator(metadata: Sequence[Any]) -> Any:
    """The field name or function that picks a union's member (None: no discriminator)."""
    for item in metadata:
        if isinstance(item, Discriminator):
            return item.discriminator
    return None


def _member(union: Any, metadata: Sequence[Any], tag: Any) -> Any:
    """The member of a discriminated union that ``tag`` (a loc segment) names, else None."""
    key = _discriminator(metadata)
    for member in get_args(union):
        inner, meta = _unwrap(member)
        if isinstance(key, str) and tag in _tags([inner], key):
            return member
        if key is not None and any(isinstance(m, Tag) and m.tag == tag for m in meta):
            return member
    return None


def _tags(members: Sequence[Any], key: str) -> list[Any]:
    """The values of the discriminating field ``key`` of a union's models."""
    tags: list[Any] = []
    for member in members:
        fields = _fields(_unwrap(member)[0]) or {}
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


def _listed(values: Sequence[Any]) -> str:
    return ", ".join(str(v) for v in values)


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= MAX_SHOWN_VALUE else text[: MAX_SHOWN_VALUE - 3] + "..."
