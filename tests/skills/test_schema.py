"""The schema helper: pydantic errors as project exceptions naming file, field, value and what
is accepted."""

from __future__ import annotations

import enum
from pathlib import Path
from typing import Annotated, Literal

import pytest
from pydantic import AfterValidator, Discriminator, Field, Tag, model_validator

from skills.errors import FileFormatError, SkillsError
from skills.schema import BY_VALUE, Issue, PathText, StrictModel, exactly, validate, versioned
from skills.schema_types import Accepts, describe


class RuleError(SkillsError, ValueError):
    """A rule's own exception, kept by validate()."""


def _even(value: int) -> int:
    if value % 2:
        raise ValueError("odd")
    return value


class Budget(StrictModel, frozen=True):
    timesteps: int = Field(ge=1)
    wall_clock_s: float | None = Field(None, gt=0)


class Pibb(StrictModel, frozen=True):
    name: Literal["pibb"]
    eliteness: float = 10.0


class Cem(StrictModel, frozen=True):
    name: Literal["cem"]
    elite_fraction: float = Field(0.5, gt=0, le=1)


class Weighted(StrictModel, frozen=True):
    weight: float = Field(ge=0, allow_inf_nan=False)


def _weight_or_mapping(value: object) -> str:
    return "mapping" if isinstance(value, dict) else "weight"


class Run(StrictModel, frozen=True):
    kind: Literal["run"]
    version: Literal[1]
    algorithm: Literal["ppo", "sac"] = "ppo"
    budget: Budget
    updater: Pibb | Cem = Field(Pibb(name="pibb"), discriminator="name")
    cost: Annotated[
        Annotated[float, Field(ge=0), Tag("weight")] | Annotated[Weighted, Tag("mapping")],
        Discriminator(_weight_or_mapping),
    ] = 0.0
    keys: list[Literal["a", "b"]] = Field(default_factory=list)
    pairs: Annotated[int, AfterValidator(_even), Accepts("an even integer")] = 0
    output: PathText = Path("runs")

    @model_validator(mode="after")
    def _allowed_output(self) -> Run:
        if self.output == Path("forbidden"):
            raise RuleError("field 'output' is a forbidden folder")
        return self


GOOD = {"kind": "run", "version": 1, "budget": {"timesteps": 5}}


def message(data: dict[str, object], source: str | None = "run.yaml") -> str:
    with pytest.raises(FileFormatError) as raised:
        validate(Run, data, source, FileFormatError)
    return str(raised.value)


def test_a_valid_file_gives_the_frozen_model_with_its_defaults() -> None:
    run = validate(Run, {**GOOD, "output": "out", "keys": ["a"]}, "run.yaml", FileFormatError)
    assert run.budget == Budget(timesteps=5) and run.output == Path("out")
    assert run.updater == Pibb(name="pibb") and run.cost == 0.0
    with pytest.raises(ValueError, match="frozen"):
        run.algorithm = "sac"  # type: ignore[misc]


def test_unknown_field_names_file_field_and_the_accepted_fields() -> None:
    assert message({**GOOD, "budget": {"timesteps": 5, "steps": 1}}) == (
        "run.yaml: unknown field 'budget.steps'; accepted: timesteps, wall_clock_s"
    )
    text = message({**GOOD, "colour": "red"})
    assert text.startswith("run.yaml: unknown field 'colour'; accepted: kind, version, algorithm")


def test_wrong_kind_or_version_names_the_expected_value() -> None:
    assert message({**GOOD, "kind": "dmp", "version": 2}) == (
        "run.yaml: field 'kind' is 'dmp', expected 'run'\n"
        "run.yaml: field 'version' is 2, expected 1"
    )


def test_a_value_outside_a_literal_lists_the_accepted_ones() -> None:
    assert message({**GOOD, "algorithm": "dqn"}) == (
        "run.yaml: field 'algorithm' is 'dqn'; accepted: ppo, sac"
    )


def test_out_of_range_numbers_name_the_bound() -> None:
    assert message({**GOOD, "budget": {"timesteps": 0}}) == (
        "run.yaml: field 'budget.timesteps' must be an integer >= 1, got 0"
    )
    assert "field 'budget.wall_clock_s' must be a number > 0 or null, got -1" in message(
        {**GOOD, "budget": {"timesteps": 3, "wall_clock_s": -1}}
    )
    assert message({**GOOD, "updater": {"name": "cem", "elite_fraction": 2}}) == (
        "run.yaml: field 'updater.elite_fraction' must be a number > 0 and <= 1, got 2"
    )


def test_values_are_not_coerced() -> None:
    assert "'budget.timesteps' must be an integer >= 1, got 5.0" in message(
        {**GOOD, "budget": {"timesteps": 5.0}}
    )
    assert "'budget.timesteps' must be an integer >= 1, got True" in message(
        {**GOOD, "budget": {"timesteps": True}}
    )


def test_nested_paths_are_dotted_and_union_tags_left_out() -> None:
    assert message({**GOOD, "updater": {"name": "pi2"}}) == (
        "run.yaml: field 'updater.name' is 'pi2'; accepted: pibb, cem"
    )
    assert message({**GOOD, "updater": {}}) == (
        "run.yaml: missing field 'updater.name' (expected one of pibb, cem)"
    )
    assert message({**GOOD, "cost": {"weight": -1}}) == (
        "run.yaml: field 'cost.weight' must be a finite number >= 0, got -1"
    )
    assert message({**GOOD, "cost": [1, 2]}) == (
        "run.yaml: field 'cost' must be a number >= 0 or a mapping with fields weight, got [1, 2]"
    )
    assert message({**GOOD, "keys": ["a", "c", "d"]}) == (
        "run.yaml: field 'keys[1]' is 'c'; accepted: a, b (and 1 more items of 'keys')"
    )


def test_missing_fields_and_a_file_that_is_no_mapping() -> None:
    assert message({"kind": "run", "version": 1}) == (
        "run.yaml: missing field 'budget' (expected a mapping with fields timesteps, wall_clock_s)"
    )
    assert message([1, 2], source=None).startswith(  # type: ignore[arg-type]
        "<data>: the file must be a mapping with fields kind, version"
    )


def test_accepts_metadata_and_path_text_say_what_the_type_cannot() -> None:
    assert message({**GOOD, "pairs": 3}) == (
        "run.yaml: field 'pairs' must be an even integer, got 3"
    )
    assert message({**GOOD, "output": ""}) == (
        "run.yaml: field 'output' must be a non-empty path, got ''"
    )


def test_a_rule_keeps_its_own_exception_class() -> None:
    with pytest.raises(RuleError, match=r"^run\.yaml: field 'output' is a forbidden folder$"):
        validate(Run, {**GOOD, "output": "forbidden"}, "run.yaml", FileFormatError)


def test_the_exception_class_may_depend_on_the_issue() -> None:
    class BudgetValueError(SkillsError, ValueError):
        pass

    def choose(issue: Issue) -> type[Exception]:
        return BudgetValueError if issue.path.startswith("budget") else FileFormatError

    with pytest.raises(BudgetValueError, match=r"'budget\.timesteps'"):
        validate(Run, {**GOOD, "budget": {"timesteps": -1}}, "run.yaml", choose)
    with pytest.raises(FileFormatError, match="'algorithm'"):
        validate(Run, {**GOOD, "algorithm": 1}, "run.yaml", choose)


def test_describe_reads_types_and_bounds() -> None:
    assert describe(Annotated[list[float], Field(min_length=1, max_length=3)]) == (
        "a list of 1 to 3 items, each a number"
    )
    assert describe(Annotated[str, Field(min_length=1)]) == "a non-empty string"
    assert describe(dict[str, int]) == "a mapping, each an integer"
    assert describe(bool | None) == "true or false or null"


class Colour(enum.StrEnum):
    RED = "red"
    BLUE = "blue"


UNITS = {"t": "s", "position": "m"}


class Header(StrictModel, frozen=True):
    kind: Literal["header"]
    version: Literal[1]
    colour: Annotated[Colour, BY_VALUE] = Colour.RED
    units: exactly(UNITS)
    size: int = Field(1, ge=1)


HEADER = {"kind": "header", "version": 1, "units": UNITS}


def header_message(data: dict[str, object]) -> str:
    with pytest.raises(FileFormatError) as raised:
        validate(Header, {**HEADER, **data}, "h.json", FileFormatError)
    return str(raised.value)


def test_an_enum_field_takes_its_values_and_lists_them() -> None:
    header = validate(Header, {**HEADER, "colour": "blue"}, None, KeyError)
    assert header.colour is Colour.BLUE
    assert header_message({"colour": "green"}) == (
        "h.json: field 'colour' is 'green'; accepted: red, blue"
    )
    assert header_message({"colour": 1}) == "h.json: field 'colour' is 1; accepted: red, blue"
    assert describe(Colour) == "one of red, blue"


def test_an_exact_field_takes_its_value_alone_and_shows_it() -> None:
    assert validate(Header, HEADER, None, KeyError).units == UNITS
    expected = "h.json: field 'units' must be {'t': 's', 'position': 'm'}, got "
    assert header_message({"units": {"t": "ms", "position": "m"}}) == (
        expected + "{'t': 'ms', 'position': 'm'}"
    )
    assert header_message({"units": "si"}) == expected + "'si'"


def test_a_file_of_another_kind_or_version_is_reported_by_those_fields_alone() -> None:
    assert header_message({"kind": "dmp", "size": 0, "colour": "green", "extra": 1}) == (
        "h.json: field 'kind' is 'dmp', expected 'header'"
    )
    with pytest.raises(FileFormatError) as raised:
        validate(Header, {"units": UNITS, "size": 0, "extra": 1}, "h.json", FileFormatError)
    assert str(raised.value) == (
        "h.json: missing field 'kind' (expected 'header')\n"
        "h.json: missing field 'version' (expected 1)"
    )
    # an unknown field next to a right kind and version is reported with the others
    assert header_message({"size": 0, "extra": 1}) == (
        "h.json: field 'size' must be an integer >= 1, got 0\n"
        "h.json: unknown field 'extra'; accepted: kind, version, colour, units, size"
    )


def test_a_versioned_schema_checks_kind_and_version_and_lets_other_fields_through() -> None:
    schema = versioned("curve", 1)
    assert schema is versioned("curve", 1)
    checked = validate(schema, {"kind": "curve", "version": 1, "points": [1]}, None, KeyError)
    assert checked.model_extra == {"points": [1]}
    with pytest.raises(FileFormatError) as raised:
        validate(schema, {"kind": "curve", "version": "1", "points": []}, "c.json", FileFormatError)
    assert str(raised.value) == "c.json: field 'version' is '1', expected 1"
