"""The option library file: its schema's messages (file, field, value, what is accepted) and the
libraries of the repository."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from hybrid_env.errors import UnknownRobotError
from hybrid_env.options import OptionLibrary, OptionSpecError, default_library_path
from hybrid_env.robot import ROBOT_NAMES
from skills.errors import FileFormatError
from skills.planning.result import SettingsError
from skills.planning.settings import UnknownPlannerError


def _library(**changes: Any) -> dict[str, Any]:
    """The iiwa14 library as data, its paths made absolute, with ``changes`` applied."""
    source = default_library_path("iiwa14")
    data = yaml.safe_load(source.read_text(encoding="utf-8"))
    data["configurations"] = str(source.parent / data["configurations"])
    for entry in data["fine"].values():
        for key in ("dmp", "demonstration"):
            if key in entry:
                entry[key] = str(source.parent / entry[key])
    data.update(changes)
    return data


def _error(tmp_path: Path, data: dict[str, Any], error: type[Exception] = FileFormatError) -> str:
    path = tmp_path / "library.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(error) as raised:
        OptionLibrary.load(path)
    return str(raised.value).removeprefix(f"{path}: ")


@pytest.mark.parametrize("robot", ROBOT_NAMES)
def test_the_repository_libraries_load(robot: str) -> None:
    library = OptionLibrary.load(default_library_path(robot))
    assert library.robot == robot and library.tick == 0.02
    assert sorted(library.fine) == ["assembly", "grasp", "place"]
    assert library.fine["grasp"].target == "block" and library.fine["grasp"].align
    assert library.fine["assembly"].gripper_events and not library.fine["assembly"].align
    assert library.planner.planning_margin == 0.015
    assert library.reference.configurations == ("grasp", "assembly")


def test_fine_skill_fields_name_the_skill_the_value_and_what_is_accepted(tmp_path: Path) -> None:
    data = _library()
    data["fine"]["grasp"]["target"] = "table"
    assert _error(tmp_path, data) == "field 'fine.grasp.target' is 'table'; accepted: block, slot"
    data = _library()
    data["fine"]["place"]["align"] = "yes"
    assert _error(tmp_path, data) == "field 'fine.place.align' must be true or false, got 'yes'"
    data = _library()
    del data["fine"]["assembly"]["dmp"]
    assert _error(tmp_path, data) == "missing field 'fine.assembly.dmp' (expected a non-empty path)"
    data = _library()
    data["fine"]["grasp"]["speed"] = 2
    assert _error(tmp_path, data) == (
        "unknown field 'fine.grasp.speed'; accepted: dmp, target, demonstration, align"
    )


def test_top_level_fields_are_checked_before_any_file_is_read(tmp_path: Path) -> None:
    assert _error(tmp_path, _library(robot="iiwa9"), UnknownRobotError) == (
        "field 'robot' unknown robot 'iiwa9'; accepted values: iiwa7, iiwa14"
    )
    assert _error(tmp_path, _library(robot=14)) == (
        "field 'robot' must be one of iiwa7, iiwa14, got 14"
    )
    assert _error(tmp_path, _library(tick=0)) == "field 'tick' must be a finite number > 0, got 0"
    assert _error(tmp_path, _library(reference_block={"block_seed": -1})) == (
        "field 'reference_block.block_seed' must be an integer >= 0, got -1"
    )
    assert _error(tmp_path, _library(planner={"planner": "RRTConnect", "colour": 1})) == (
        "unknown field 'planner.colour'; accepted: planner, time_limit, planning_margin, "
        "simplify_time, edge_resolution, interpolation_step, dense_check_step"
    )
    missing = _library()
    del missing["fine"]
    assert _error(tmp_path, missing).startswith("missing field 'fine' (expected a mapping, each")


def test_another_kind_or_version_is_reported_alone(tmp_path: Path) -> None:
    assert _error(tmp_path, _library(kind="configurations", colour="red")) == (
        "field 'kind' is 'configurations', expected 'option_library'"
    )
    assert _error(tmp_path, _library(version=2)) == "field 'version' is 2, expected 1"


def test_robot_and_planner_errors_keep_their_classes_and_name_the_file(tmp_path: Path) -> None:
    message = _error(tmp_path, _library(planner={"time_limit": -1.0}), SettingsError)
    assert message == "field 'planner' time_limit is -1.0, expected a finite value > 0"
    message = _error(tmp_path, _library(planner={"planner": "RRT"}), UnknownPlannerError)
    assert message.startswith("field 'planner' unknown planner 'RRT'; accepted values: RRTConnect")


def test_contact_settings_default_and_read_from_the_file(tmp_path: Path) -> None:
    path = tmp_path / "library.yaml"
    data = _library(contact={"search_radius": 0.02, "press_force": 3.0})
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    contact = OptionLibrary.load(path).contact
    assert contact.search_radius == 0.02 and contact.press_force == 3.0
    assert contact.search_pitch == 0.003 and contact.recentre_attempts == 2
    assert contact.seated_height == 0.008
    assert OptionLibrary.load(default_library_path("iiwa14")).contact.search_radius == 0.03


@pytest.mark.parametrize(
    ("contact", "error", "message"),
    [
        ({"search_radius": 0.2}, FileFormatError, "contact.search_radius"),
        ({"press_force": 50.0}, FileFormatError, "contact.press_force"),
        ({"serch_radius": 0.01}, FileFormatError, "unknown field 'contact.serch_radius'"),
        ({"recentre_attempts": 1.5}, FileFormatError, "contact.recentre_attempts"),
        (
            {"search_pitch": 0.04},
            OptionSpecError,
            "field 'contact' search_pitch (0.04 m) must be below search_radius (0.03 m)",
        ),
        (
            {"drop_height": 0.03},
            OptionSpecError,
            "field 'contact' drop_height (0.03 m) must be below press_depth (0.025 m)",
        ),
    ],
)
def test_bad_contact_settings_name_the_field(
    tmp_path: Path, contact: dict[str, Any], error: type[Exception], message: str
) -> None:
    assert message in _error(tmp_path, _library(contact=contact), error)
