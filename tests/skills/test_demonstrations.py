"""Tests of skills.demonstrations: validation, properties, recording buffer and files."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from skills import spatial as quat
from skills.demonstrations import Demonstration, DemonstrationError, RecordingBuffer
from skills.dmp import CartesianDMP
from skills.errors import FileFormatError


def samples(n: int = 50) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 0.3 m straight line along x in 0.49 s while turning 0.5 rad about z."""
    t = 0.01 * np.arange(n)
    position = np.stack((0.3 * t / t[-1], np.full(n, 0.1), np.full(n, 0.2)), axis=1)
    quaternion = quat.from_rotation_vector(np.outer(t / t[-1], [0.0, 0.0, 0.5]))
    return t, position, quaternion


def test_valid_demonstration_has_duration_and_path_length() -> None:
    t, position, quaternion = samples()
    demo = Demonstration(t, position, quaternion, gripper=np.linspace(0.08, 0.0, 50))
    assert len(demo) == 50
    assert demo.duration == pytest.approx(0.49)
    assert demo.path_length == pytest.approx(0.3, abs=1e-12)
    assert demo.joint_positions is None
    assert demo.gripper is not None and demo.gripper[0] == pytest.approx(0.08)


def test_demonstration_is_immutable() -> None:
    demo = Demonstration(*samples())
    with pytest.raises(dataclasses.FrozenInstanceError):
        demo.t = np.zeros(3)  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        demo.position[0, 0] = 1.0


def test_quaternion_signs_are_made_continuous() -> None:
    t, position, quaternion = samples()
    flipped = quaternion * np.where(np.arange(50) % 3 == 1, -1.0, 1.0)[:, None]
    demo = Demonstration(t, position, flipped)
    assert np.all(np.einsum("ij,ij->i", demo.quaternion[1:], demo.quaternion[:-1]) >= 0.0)
    np.testing.assert_allclose(demo.quaternion, quaternion, atol=1e-15)


def test_non_unit_quaternions_are_rejected_unless_normalised() -> None:
    t, position, quaternion = samples()
    scaled = quaternion.copy()
    scaled[7] *= 1.001
    with pytest.raises(
        DemonstrationError, match=r"quaternion\[7\] has norm 1.001; unit quaternions .* 1e-06"
    ):
        Demonstration(t, position, scaled)
    demo = Demonstration(t, position, scaled, normalise=True)
    np.testing.assert_allclose(np.linalg.norm(demo.quaternion, axis=1), 1.0, atol=1e-15)
    scaled[3] = 0.0
    with pytest.raises(DemonstrationError, match=r"quaternion\[3\] has norm 0; normalise"):
        Demonstration(t, position, scaled, normalise=True)


def test_invalid_samples_raise_precise_errors() -> None:
    t, position, quaternion = samples()
    backwards = t.copy()
    backwards[5] = backwards[4]
    with pytest.raises(DemonstrationError, match=r"t must increase strictly .* t\[5\] = 0.04"):
        Demonstration(backwards, position, quaternion)
    nan = position.copy()
    nan[12, 2] = np.nan
    with pytest.raises(DemonstrationError, match=r"position must be finite .* \(12, 2\) is nan"):
        Demonstration(t, nan, quaternion)
    with pytest.raises(DemonstrationError, match="at least 10 samples, got 9"):
        Demonstration(t[:9], position[:9], quaternion[:9])
    with pytest.raises(DemonstrationError, match=r"position must have shape \(50, 3\)"):
        Demonstration(t, position[:, :2], quaternion)
    with pytest.raises(DemonstrationError, match=r"joint_positions must have shape \(50, 7\)"):
        Demonstration(t, position, quaternion, joint_positions=np.zeros((50, 6)))
    with pytest.raises(DemonstrationError, match="t must be 1-D"):
        Demonstration(t[:, None], position, quaternion)


def test_recording_buffer_grows_and_builds_a_demonstration() -> None:
    t, position, quaternion = samples(300)
    joints = np.linspace(-1.0, 1.0, 300 * 7).reshape(300, 7)
    buffer = RecordingBuffer(record_joint_positions=True, capacity=16)
    for k in range(300):
        buffer.append(t[k], position[k], quaternion[k], joint_positions=joints[k])
    assert len(buffer) == 300
    assert buffer.capacity == 512
    demo = buffer.to_demonstration()
    np.testing.assert_array_equal(demo.t, t)
    np.testing.assert_array_equal(demo.position, position)
    assert demo.joint_positions is not None
    np.testing.assert_array_equal(demo.joint_positions, joints)
    buffer.clear()
    assert len(buffer) == 0 and buffer.capacity == 512


def test_recording_buffer_rejects_inconsistent_samples() -> None:
    t, position, quaternion = samples()
    buffer = RecordingBuffer(record_gripper=True)
    with pytest.raises(DemonstrationError, match="requires gripper"):
        buffer.append(t[0], position[0], quaternion[0])
    with pytest.raises(DemonstrationError, match="created without joint_positions"):
        buffer.append(t[0], position[0], quaternion[0], joint_positions=np.zeros(7), gripper=0.1)
    buffer.append(t[1], position[1], quaternion[1], gripper=0.1)
    with pytest.raises(DemonstrationError, match=r"t must increase strictly \(s\); 0.01 follows"):
        buffer.append(t[1], position[1], quaternion[1], gripper=0.1)
    with pytest.raises(DemonstrationError, match=r"position must have shape \(3,\)"):
        buffer.append(t[2], position[2, :2], quaternion[2], gripper=0.1)
    assert len(buffer) == 1
    with pytest.raises(DemonstrationError, match="at least 10 samples, got 1"):
        buffer.to_demonstration()
    with pytest.raises(DemonstrationError, match="capacity must be an integer >= 1"):
        RecordingBuffer(capacity=0)


def test_save_load_round_trip(tmp_path: Path) -> None:
    t, position, quaternion = samples()
    demo = Demonstration(
        t, position, quaternion, joint_positions=np.zeros((50, 7)), gripper=np.ones(50)
    )
    path = tmp_path / "demos" / "grasp.npz"
    demo.save(path)
    loaded = Demonstration.load(path)
    for name in ("t", "position", "quaternion", "joint_positions", "gripper"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(demo, name))
    header = json.loads(str(np.load(path)["header"]))
    assert header == {
        "kind": "demonstration",
        "version": 1,
        "units": {"t": "s", "position": "m", "joint_positions": "rad"},
        "frame": "world",
        "quaternion_order": "wxyz",
    }
    minimal = Demonstration(t, position, quaternion)
    minimal.save(path)
    assert Demonstration.load(path).gripper is None


def test_load_rejects_foreign_corrupt_and_invalid_files(tmp_path: Path) -> None:
    t, position, quaternion = samples()
    dmp_file = tmp_path / "dmp.npz"
    CartesianDMP.fit(t, position, quaternion).save(dmp_file)
    with pytest.raises(FileFormatError) as foreign:
        Demonstration.load(dmp_file)
    # the kind alone: not every field of the DMP header that a demonstration's lacks
    assert str(foreign.value) == (
        f"{dmp_file}: field 'kind' is 'cartesian_dmp', expected 'demonstration'"
    )
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(b"\x00" * 64)
    with pytest.raises(FileFormatError, match=r"corrupt\.npz"):
        Demonstration.load(corrupt)
    header = Demonstration(t, position, quaternion).header()
    backwards = t.copy()
    backwards[20] = 0.0
    invalid = tmp_path / "invalid.npz"
    np.savez(invalid, header=np.array(json.dumps(header)), t=backwards, position=position,
             quaternion=quaternion)  # fmt: skip
    with pytest.raises(FileFormatError, match=r"invalid.npz: t must increase strictly"):
        Demonstration.load(invalid)
    header["frame"] = "base"
    np.savez(invalid, header=np.array(json.dumps(header)), t=t, position=position,
             quaternion=quaternion)  # fmt: skip
    with pytest.raises(FileFormatError, match="field 'frame' is 'base', expected 'world'"):
        Demonstration.load(invalid)
    header["frame"] = "world"
    header["units"] = {**header["units"], "t": "ms"}
    np.savez(invalid, header=np.array(json.dumps(header)), t=t, position=position,
             quaternion=quaternion)  # fmt: skip
    with pytest.raises(FileFormatError, match=r"field 'units' must be \{'t': 's', 'position'"):
        Demonstration.load(invalid)
    header = {**Demonstration(t, position, quaternion).header(), "note": "x"}
    np.savez(invalid, header=np.array(json.dumps(header)), t=t, position=position,
             quaternion=quaternion)  # fmt: skip
    with pytest.raises(FileFormatError) as unknown:
        Demonstration.load(invalid)
    assert str(unknown.value) == (
        f"{invalid}: unknown field 'note'; accepted: kind, version, units, frame, quaternion_order"
    )
    del header["note"]
    header["version"] = 3
    np.savez(invalid, header=np.array(json.dumps(header)), t=t, position=position)
    with pytest.raises(FileFormatError, match="field 'version' is 3, expected 1"):
        Demonstration.load(invalid)
    header["version"] = 1
    np.savez(invalid, header=np.array(json.dumps(header)), t=t, position=position)
    with pytest.raises(FileFormatError, match="missing array 'quaternion'"):
        Demonstration.load(invalid)
