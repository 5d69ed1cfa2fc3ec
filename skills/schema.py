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

What is accepted is read from the field's type and bounds; the metadata
:class:`~skills.schema_types.Accepts` states it where the type cannot
(``Annotated[datetime, BeforeValidator(...), Accepts("an ISO-8601 time")]``). An enum field
takes its members' values with the metadata :data:`BY_VALUE`; a field that takes one fixed
value that no ``Literal`` can spell (a mapping of units) is :func:`exactly` that value. A file
whose ``kind`` or ``version`` is wrong or missing is reported by those fields alone (its other
fields follow another format); :func:`versioned` is the schema of those two fields alone, for a
format whose reader checks the others itself.
A validator that merely rejects a value raises a plain ``ValueError`` (the message then says
what the field accepts); a rule that explains itself raises one of the project's exceptions
(a ``ValueError`` subclass), which :func:`validate` raises again with the file and the field.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar, get_args, get_origin

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Strict,
    ValidationError,
    create_model,
)

from skills.schema_types import (
    Accepts,
    choices,
    describe,
    discriminator,
    fields_of,
    is_union,
    listed,
    non_null,
    tags,
    union_member,
    unwrap,
)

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
        "enum",
        "union_tag_invalid",
        "string_too_short",
        "string_too_long",
        "string_pattern_mismatch",
        "value_error",
    }
)
"""Pydantic error types of a value of the right type but out of what is accepted."""

HEADER_FIELDS = ("kind", "version")
"""The fields that say which format a file is in (a file wrong in one is reported by them alone)."""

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


def _path(value: object) -> Path:
    if isinstance(value, Path):
        return value
    if isinstance(value, str) and value:
        return Path(value)
    raise ValueError("not a non-empty string")


PathText = Annotated[Path, BeforeValidator(_path), Accepts("a non-empty path")]
"""A file or folder path, given as a non-empty string."""

BY_VALUE = Strict(False)
"""Metadata of an enum field given as one of its members' values
(``Annotated[Formulation, BY_VALUE]``); a strict enum field takes only the members."""


def exactly(value: object) -> Any:
    """The annotation of a field that takes ``value`` alone (compared with ``==``), such as a
    header's mapping of units; a message shows ``value`` as what is accepted."""

    def check(given: object) -> object:
        if given != value:
            raise ValueError("not the fixed value")
        return given

    return Annotated[type(value), AfterValidator(check), Accepts(repr(value))]


@functools.cache
def versioned(kind: str, version: int) -> type[BaseModel]:
    """The schema of a file's ``kind`` and ``version`` fields alone, its other fields let through
    (for a format whose reader checks those itself)."""
    return create_model(
        f"Versioned_{kind}_{version}",
        __config__=ConfigDict(extra="allow", strict=True),
        kind=(Literal[kind], ...),
        version=(Literal[version], ...),
    )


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
    bad items are dropped); those of :data:`HEADER_FIELDS` alone where there are any."""
    found: dict[str, Issue] = {}
    for error in exc.errors():
        issue = _issue(model, data, error)
        found.setdefault(issue.message, issue)
    paths = [issue.path for issue in found.values()]
    kept = [issue for issue in found.values() if not any(_inside(p, issue.path) for p in paths)]
    header = [i for i in kept if i.path in HEADER_FIELDS and i.kind != "unknown"]
    return _items_merged(header or kept)


def _items_merged(found: list[Issue]) -> list[Issue]:
    """The issues, those of the same kind in several items of one list as the first one and a
    count."""
    groups: dict[tuple[str, str], list[Issue]] = {}
    for issue in found:
        container, bracket, _ = issue.path.rpartition("[")
        item = bool(bracket) and issue.path.endswith("]")
        key = (container, issue.kind) if item else (issue.path, issue.message)
        groups.setdefault(key, []).append(issue)
    merged = []
    for (container, _), (first, *others) in groups.items():
        if others:
            more = f" (and {len(others)} more items of {container!r})"
            first = Issue(first.path, first.kind, first.message + more, first.cause)
        merged.append(first)
    return merged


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
        names = ", ".join(fields_of(spot.parent) or ())
        return Issue(spot.path, "unknown", f"unknown field {spot.path!r}; accepted: {names}")
    if kind == "missing":
        expected = describe(spot.annotation, spot.metadata)
        return Issue(spot.path, "missing", f"missing field {spot.path!r} (expected {expected})")
    nav, nav_meta = non_null(spot.annotation, spot.metadata)
    key = discriminator(nav_meta)
    if kind in ("union_tag_invalid", "union_tag_not_found") and isinstance(key, str):
        path = f"{spot.path}.{key}" if spot.path else key
        accepted = listed(tags(get_args(nav), key))
        if kind == "union_tag_not_found":
            return Issue(path, "missing", f"missing field {path!r} (expected one of {accepted})")
        tag = error["ctx"]["tag"]
        return Issue(path, "value", f"field {path!r} is {tag!r}; accepted: {accepted}")
    values = choices(nav)
    if kind in ("enum", "literal_error") and values is not None:
        if len(values) == 1:
            return Issue(spot.path, "value", f"{subject} is {value!r}, expected {values[0]!r}")
        return Issue(spot.path, "value", f"{subject} is {value!r}; accepted: {listed(values)}")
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
        tp, meta = unwrap(tp, meta)
        nav, nav_meta = non_null(tp, meta)
        if is_union(nav):
            member = union_member(nav, nav_meta, segment)
            if member is None or index == len(loc) - 1:
                return _Spot(path, tp, meta, parent, value, union=member is None)
            tp, meta = member, ()
            index += 1
            continue
        fields = fields_of(nav)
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


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= MAX_SHOWN_VALUE else text[: MAX_SHOWN_VALUE - 3] + "..."
