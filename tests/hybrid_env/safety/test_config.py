"""Safety configurations: the stored profiles load, bad files and bad env arguments are refused
with messages naming the field and what is accepted."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from hybrid_env.envs.arguments import EnvSpecError, safety_config
from hybrid_env.safety import PROFILES, SafetyConfigError, load_safety, profile_path


@pytest.mark.parametrize("profile", PROFILES)
def test_profiles_load(profile: str) -> None:
    config = safety_config(profile)
    assert config is not None and config.profile == profile


def test_profiles_tcp_speeds() -> None:
    default, collaborative = safety_config("default"), safety_config("collaborative")
    assert default is not None and collaborative is not None
    assert default.cartesian_velocity.tcp_speed == pytest.approx(2.0)
    assert collaborative.cartesian_velocity.tcp_speed == pytest.approx(0.25)


def test_off_is_none() -> None:
    assert safety_config("off") is None


def _write(tmp_path: Path, **changes: object) -> Path:
    spec = yaml.safe_load(profile_path("default").read_text(encoding="utf-8"))
    for dotted, value in changes.items():
        section, _, field = dotted.partition("__")
        if field:
            spec[section][field] = value
        else:
            spec[section] = value
    path = tmp_path / "safety.yaml"
    path.write_text(yaml.safe_dump(spec), encoding="utf-8")
    return path


def test_a_valid_file_is_accepted(tmp_path: Path) -> None:
    config = safety_config(str(_write(tmp_path, cartesian_velocity__tcp_speed=0.5)))
    assert config is not None and config.cartesian_velocity.tcp_speed == 0.5


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"kind": "training"}, "field 'kind' is 'training', expected 'safety'"),
        ({"version": 2}, "field 'version' is 2, expected 1"),
        ({"axis_velocity__fraction": 1.2}, "field 'axis_velocity.fraction' must be"),
        ({"collision__joint_torque": [10.0] * 6}, "field 'collision.joint_torque'"),
        ({"collision__reaction": "stop2"}, "is 'stop2'; accepted: stop0, stop1"),
        ({"stops__speed": 1.0}, "unknown field 'stops.speed'"),
    ],
)
def test_bad_files_are_refused(tmp_path: Path, changes: dict[str, object], message: str) -> None:
    path = _write(tmp_path, **changes)
    with pytest.raises(SafetyConfigError) as caught:
        load_safety(path)
    assert str(path) in str(caught.value)
    assert message in str(caught.value)


def test_unknown_safety_argument() -> None:
    with pytest.raises(EnvSpecError, match="accepted: default, collaborative, off"):
        safety_config("strict")


def test_unreadable_file(tmp_path: Path) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text("kind: [", encoding="utf-8")
    with pytest.raises(SafetyConfigError, match="cannot read the safety configuration"):
        load_safety(path)
