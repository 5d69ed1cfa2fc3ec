"""Named joint configurations: round trips, validation, and files left intact on every error."""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest
import yaml

import skills.fileio
from skills.configurations import (
    ConfigurationNameError,
    ConfigurationStore,
    JointCountError,
    JointLimitError,
    NonFiniteJointError,
    UnknownConfigurationError,
)
from skills.errors import FileFormatError, SkillsError

JOINTS = tuple(f"joint{i}" for i in range(1, 8))
LOWER = np.array([-2.96706, -2.0944, -2.96706, -2.0944, -2.96706, -2.0944, -3.05433])
UPPER = -LOWER
HOME = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0])
ABOVE = np.array([0.1234567890123, 0.7, -0.2, -1.0, 0.05, 1.1, 0.3])


def open_store(path: Path, robot: str = "iiwa14") -> ConfigurationStore:
    return ConfigurationStore(path, robot, JOINTS, LOWER, UPPER)


@pytest.fixture
def path(tmp_path: Path) -> Path:
    return tmp_path / "cell" / "configurations.yaml"


@pytest.fixture
def filled(path: Path) -> ConfigurationStore:
    store = open_store(path)
    store.store("home", HOME)
    store.store("above_feeder", ABOVE)
    return store


def test_store_and_reload_round_trip_is_exact(filled: ConfigurationStore, path: Path) -> None:
    again = open_store(path)
    assert again.names() == ["home", "above_feeder"]
    np.testing.assert_array_equal(again.get("above_feeder"), ABOVE)
    np.testing.assert_array_equal(again.get("home"), HOME)
    document = yaml.safe_load(path.read_text())
    assert document["version"] == 1
    assert document["kind"] == "configurations"
    assert document["robot"] == "iiwa14"
    assert document["joint_names"] == list(JOINTS)
    stamp = datetime.fromisoformat(document["configurations"]["home"]["stored_at"])
    assert stamp.tzinfo is not None and stamp.utcoffset().total_seconds() == 0
    assert abs((datetime.now(UTC) - stamp).total_seconds()) < 60.0
    assert again.entry("home").stored_at == stamp


def test_store_overwrites_an_existing_name(filled: ConfigurationStore, path: Path) -> None:
    moved = HOME + 0.25
    filled.store("home", moved)
    assert filled.names() == ["home", "above_feeder"]
    np.testing.assert_array_equal(open_store(path).get("home"), moved)
    assert len(yaml.safe_load(path.read_text())["configurations"]) == 2


def test_remove_then_reload(filled: ConfigurationStore, path: Path) -> None:
    filled.remove("home")
    assert filled.names() == ["above_feeder"]
    assert "home" not in open_store(path)
    other = open_store(path)
    filled.store("home", HOME)
    other.reload()
    assert other.names() == ["above_feeder", "home"]


def test_get_returns_a_copy(filled: ConfigurationStore) -> None:
    q = filled.get("home")
    q[0] = 1.0
    assert filled.get("home")[0] == 0.0


def test_unknown_name_lists_the_known_names(filled: ConfigurationStore, path: Path) -> None:
    before = path.read_bytes()
    with pytest.raises(UnknownConfigurationError) as info:
        filled.get("pregrasp")
    assert "home, above_feeder" in str(info.value)
    assert "'pregrasp'" in str(info.value)
    assert isinstance(info.value, KeyError) and isinstance(info.value, SkillsError)
    with pytest.raises(UnknownConfigurationError, match="home, above_feeder"):
        filled.remove("pregrasp")
    assert path.read_bytes() == before


@pytest.mark.parametrize(
    ("name", "q", "error"),
    [
        ("home", HOME[:6], JointCountError),
        ("home", np.append(HOME, 0.0), JointCountError),
        ("home", np.where(np.arange(7) == 3, np.nan, HOME), NonFiniteJointError),
        ("home", np.where(np.arange(7) == 1, np.inf, HOME), NonFiniteJointError),
        ("home", np.where(np.arange(7) == 6, 3.1, HOME), JointLimitError),
        ("home", np.where(np.arange(7) == 1, -2.1, HOME), JointLimitError),
        ("2nd_pose", HOME, ConfigurationNameError),
        ("pre-grasp", HOME, ConfigurationNameError),
        ("class", HOME, ConfigurationNameError),
        ("", HOME, ConfigurationNameError),
    ],
)
def test_invalid_store_is_rejected_and_file_unchanged(
    filled: ConfigurationStore, path: Path, name: str, q: np.ndarray, error: type[Exception]
) -> None:
    before = path.read_bytes()
    with pytest.raises(error) as info:
        filled.store(name, q)
    assert isinstance(info.value, ValueError)
    assert path.read_bytes() == before
    assert filled.names() == ["home", "above_feeder"]


def test_limit_error_names_the_joint(filled: ConfigurationStore) -> None:
    with pytest.raises(JointLimitError, match=r"joint7 = 3\.1 not in \[-3\.05433, 3\.05433\]"):
        filled.store("home", np.where(np.arange(7) == 6, 3.1, HOME))


def test_corrupt_yaml_is_rejected_and_left_as_is(path: Path) -> None:
    path.parent.mkdir(parents=True)
    path.write_bytes(b"version: 1\nkind: configurations\nconfigurations: {home: [0, 1\n")
    before = path.read_bytes()
    with pytest.raises(FileFormatError, match="not a valid YAML file") as info:
        open_store(path)
    assert str(path) in str(info.value)
    assert path.read_bytes() == before


def test_corrupted_after_opening_blocks_writes(filled: ConfigurationStore, path: Path) -> None:
    path.write_bytes(b"{{{ not yaml")
    with pytest.raises(FileFormatError):
        filled.store("home", HOME)
    with pytest.raises(FileFormatError):
        filled.remove("home")
    assert path.read_bytes() == b"{{{ not yaml"


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("kind", "dmp", r"field 'kind' is 'dmp', expected 'configurations'"),
        ("version", 2, r"field 'version' is 2, expected 1"),
        ("robot", "iiwa7", r"field 'robot' is 'iiwa7', expected 'iiwa14'"),
        ("joint_names", ["a", "b"], r"field 'joint_names' is \['a', 'b'\], expected \['joint1'"),
        (
            "configurations",
            [1, 2],
            r"field 'configurations' must be a mapping, each a mapping with fields joints, "
            r"stored_at, or null, got \[1, 2\]",
        ),
    ],
)
def test_foreign_file_is_rejected_and_left_as_is(
    filled: ConfigurationStore, path: Path, field: str, value: object, message: str
) -> None:
    document = yaml.safe_load(path.read_text())
    document[field] = value
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    before = path.read_bytes()
    with pytest.raises(FileFormatError, match=message) as info:
        open_store(path)
    assert str(path) in str(info.value)
    with pytest.raises(FileFormatError, match=message):
        filled.store("third", HOME)
    assert path.read_bytes() == before


def test_robot_mismatch_from_the_store_side(filled: ConfigurationStore, path: Path) -> None:
    before = path.read_bytes()
    with pytest.raises(FileFormatError, match=r"field 'robot' is 'iiwa14', expected 'iiwa7'"):
        open_store(path, robot="iiwa7")
    assert path.read_bytes() == before


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ({"joints": [0.0] * 6, "stored_at": "2025-01-31T12:00:00Z"}, r"shape \(6,\), expected"),
        ({"joints": [0.0] * 6 + [4.0], "stored_at": "2025-01-31T12:00:00Z"}, "joint7 = 4"),
        (
            {"joints": ["a"] * 7, "stored_at": "2025-01-31T12:00:00Z"},
            r"'configurations.bad.joints\[0\]' must be a number, got 'a' \(and 6 more items",
        ),
        ({"joints": [0.0] * 7}, r"missing field 'configurations.bad.stored_at'"),
        (
            {"joints": [0.0] * 7, "stored_at": "yesterday"},
            "'configurations.bad.stored_at' must be an ISO-8601 time such as '2025-01-31T12:00:00Z'"
            ", got 'yesterday'",
        ),
    ],
)
def test_invalid_entry_in_file_names_the_field(
    filled: ConfigurationStore, path: Path, entry: dict[str, object], message: str
) -> None:
    document = yaml.safe_load(path.read_text())
    document["configurations"]["bad"] = entry
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    before = path.read_bytes()
    with pytest.raises(FileFormatError, match=message) as info:
        open_store(path)
    assert "configurations.bad" in str(info.value)
    assert path.read_bytes() == before


def test_failing_dump_leaves_file_and_store_intact(
    filled: ConfigurationStore, path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    before = path.read_bytes()

    def broken_dump(*args: object, **kwargs: object) -> str:
        raise RuntimeError("disk full")

    monkeypatch.setattr(yaml, "safe_dump", broken_dump)
    with pytest.raises(RuntimeError, match="disk full"):
        filled.store("third", HOME)
    assert path.read_bytes() == before
    assert filled.names() == ["home", "above_feeder"]


def test_exception_mid_write_leaves_file_intact(
    filled: ConfigurationStore, path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    before = path.read_bytes()

    def broken_replace(source: str, target: object) -> None:
        assert Path(source).read_bytes() != before
        raise OSError("power cut")

    monkeypatch.setattr(skills.fileio.os, "replace", broken_replace)
    with pytest.raises(OSError, match="power cut"):
        filled.remove("home")
    assert path.read_bytes() == before
    assert filled.names() == ["home", "above_feeder"]
    assert sorted(p.name for p in path.parent.iterdir()) == [path.name]


def test_missing_file_is_an_empty_store_created_on_first_store(path: Path) -> None:
    store = open_store(path)
    assert store.names() == []
    assert not path.exists()
    with pytest.raises(UnknownConfigurationError, match="known configurations: none"):
        store.get("home")
    store.store("home", HOME)
    assert path.exists()
