"""Tests of hybrid_env.teaching and scripts.record_demonstration: simulated kinesthetic
teaching, the committed demonstrations and the setup-effort comparison (published Fig. 13)."""

from __future__ import annotations

import math
import sys
from dataclasses import replace
from pathlib import Path

import fake_viewer
import mujoco
import numpy as np
import pytest
from scipy.signal import butter, sosfiltfilt

from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
from hybrid_env.errors import HybridEnvError
from hybrid_env.grasping import PLACE_CLEARANCE, nominal_block_pose_in_tcp
from hybrid_env.robot import GRIPPER_CLOSED, GRIPPER_OPEN, ROBOT_NAMES
from hybrid_env.teaching.errors import (
    HumanModelError,
    TeachingSpecError,
    UnknownDemonstrationError,
)
from hybrid_env.teaching.hand import SimulatedHand
from hybrid_env.teaching.hand_path import HandPath, Waypoint, plan_hand_path
from hybrid_env.teaching.human import FOCUSED, HumanStyle
from hybrid_env.teaching.interactive import GRIPPER_KEY, RECORD_KEY, teach_interactive
from hybrid_env.teaching.poses import MAX_CARRY_ARC, carry_waypoints, grasp_pose, place_pose
from hybrid_env.teaching.recording import TeachingResult, start_at
from hybrid_env.teaching.scripted import (
    KINDS,
    START_CONFIGURATIONS,
    demonstrate,
    grasp_demonstration,
)
from scripts import record_demonstration
from skills import spatial as quat
from skills.demonstrations import Demonstration
from skills.dmp import CartesianDMP

ROOT = Path(__file__).resolve().parents[3]
DOWN = np.array([0.0, 1.0, 0.0, 0.0])
"""The gripper pointing down (a half turn about x)."""


def committed(robot: str, kind: str) -> Demonstration:
    return Demonstration.load(ROOT / "configs" / "demonstrations" / robot / f"{kind}.npz")


def tremor_band_rms(position: np.ndarray, rate: float) -> float:
    """RMS (m) of the 7-14 Hz content of a sampled position path (N, 3)."""
    sos = butter(4, (7.0, 14.0), btype="bandpass", fs=rate, output="sos")
    band = sosfiltfilt(sos, position, axis=0)
    return float(np.sqrt(np.mean(np.sum(band**2, axis=1))))


@pytest.fixture(scope="module")
def env14() -> IiwaBlockAssemblyEnv:
    env = IiwaBlockAssemblyEnv(robot="iiwa14")
    env.reset(seed=0)
    return env


@pytest.fixture(scope="module")
def configurations14(env14: IiwaBlockAssemblyEnv) -> dict[str, np.ndarray]:
    return record_demonstration.load_configurations(env14.scene)


@pytest.fixture(scope="module")
def grasp14(env14: IiwaBlockAssemblyEnv, configurations14: dict[str, np.ndarray]) -> TeachingResult:
    return demonstrate("grasp", env14, configurations14, seed=0)


# ---------------------------------------------------------------- the human-like hand path


def test_minimum_jerk_and_slerp_end_points() -> None:
    s = np.linspace(0.0, 1.0, 11)
    profile = quat.minimum_jerk(s)
    assert profile[0] == 0.0 and profile[-1] == 1.0 and profile[5] == pytest.approx(0.5)
    assert np.all(np.diff(profile) > 0.0)
    turned = quat.from_rotation_vector(np.array([0.0, 0.0, 1.2]))
    path = quat.slerp(DOWN, quat.multiply(turned, DOWN), s)
    np.testing.assert_allclose(path[0], DOWN, atol=1e-15)
    np.testing.assert_allclose(quat.angle_between(path, DOWN), 1.2 * s, atol=1e-12)


def test_hand_path_is_seeded_and_ends_on_the_last_waypoint() -> None:
    start = np.array([0.5, 0.0, 1.0])
    below = start - np.array([0.0, 0.0, 0.1])
    goal = Waypoint(below, DOWN, gripper=GRIPPER_CLOSED, dwell=0.5)

    def plan(seed: int) -> HandPath:
        return plan_hand_path(
            start, DOWN, [goal], FOCUSED, np.random.default_rng(seed), gripper=1.0
        )

    first, again, other = plan(3), plan(3), plan(4)
    np.testing.assert_array_equal(first.position, again.position)
    assert len(first) != len(other) or not np.allclose(first.position, other.position)
    np.testing.assert_allclose(first.clean_position[0], start)
    np.testing.assert_allclose(first.clean_position[-1], goal.position, atol=1e-12)
    assert first.gripper[0] == 1.0 and first.gripper[-1] == 0.0
    closing = int(np.flatnonzero(first.gripper == 0.0)[0])
    assert first.duration - closing * first.dt == pytest.approx(0.5, abs=2e-3)
    deviation = np.linalg.norm(first.position - first.clean_position, axis=1)
    assert 0.2e-3 < float(np.sqrt(np.mean(deviation**2))) < 3e-3


def test_hand_path_has_tremor_hesitation_and_overshoot() -> None:
    start = np.array([0.5, 0.0, 1.0])
    goal = Waypoint(start + np.array([0.2, 0.0, 0.0]), DOWN)
    hesitant = replace(FOCUSED, hesitation_probability=1.0, overshoot=0.05, wander=0.0)
    path = plan_hand_path(start, DOWN, [goal], hesitant, np.random.default_rng(0))
    tremor = path.position - path.clean_position
    rate = 1.0 / path.dt
    assert tremor_band_rms(tremor, rate) == pytest.approx(
        math.sqrt(3.0) * hesitant.tremor, rel=0.25
    )
    speed = np.linalg.norm(np.gradient(path.clean_position, path.dt, axis=0), axis=1)
    moving = speed > 1e-3
    starts = np.flatnonzero(moving[1:] & ~moving[:-1])
    assert len(starts) >= 3, "a pause before, one halfway and the correction after it"
    assert float(np.max(path.clean_position[:, 0])) > goal.position[0] + 0.005
    assert path.clean_position[-1, 0] == pytest.approx(goal.position[0])


def test_invalid_operator_parameters_are_rejected() -> None:
    with pytest.raises(HumanModelError, match="peak_speed must be a finite number > 0"):
        HumanStyle(peak_speed=0.0)
    with pytest.raises(HumanModelError, match="hesitation_probability must be in"):
        HumanStyle(hesitation_probability=1.5)
    with pytest.raises(HumanModelError, match="hesitation_duration"):
        HumanStyle(hesitation_duration=(1.0, 0.5))
    with pytest.raises(HumanModelError, match="unit quaternion"):
        Waypoint(np.zeros(3), np.array([1.0, 1.0, 0.0, 0.0]))
    with pytest.raises(HumanModelError, match="gripper must be in"):
        Waypoint(np.zeros(3), DOWN, gripper=2.0)
    with pytest.raises(HumanModelError, match="stiffness"):
        SimulatedHand(stiffness=-300.0)
    error = HumanModelError("x")
    assert isinstance(error, HybridEnvError) and isinstance(error, ValueError)


def test_carry_goes_around_the_base_in_front() -> None:
    right = (np.array([0.0, -0.6, 0.9]), DOWN)
    left = (np.array([0.0, 0.6, 0.95]), quat.multiply(quat.from_rotation_vector([0, 0, 0.3]), DOWN))
    vias = carry_waypoints(np.zeros(3), right, left)
    points = np.array([right[0], *(via.position for via in vias), left[0]])
    bearings = np.arctan2(points[:, 1], points[:, 0])
    assert len(vias) == 2
    assert np.all(np.diff(bearings) > 0.0) and np.all(np.diff(bearings) <= MAX_CARRY_ARC + 1e-9)
    np.testing.assert_allclose(np.hypot(points[:, 0], points[:, 1]), 0.6)
    assert np.all(points[1:-1, 0] > 0.25), "in front of the robot, not through its base"
    for via in vias:
        assert float(quat.angle_between(via.quaternion, DOWN)) < math.pi


# ---------------------------------------------------------------- poses and errors


def test_place_pose_holds_the_block_3_mm_above_its_slot(env14: IiwaBlockAssemblyEnv) -> None:
    position, attitude = place_pose(env14)
    in_hand = nominal_block_pose_in_tcp(env14.scene, 0)
    block_position, block_quaternion = np.empty(3), np.empty(4)
    mujoco.mju_mulPose(block_position, block_quaternion, position, attitude, *in_hand)
    target_position, target_quaternion = env14.scene.target_pose(0)
    lifted = target_position + np.array([0.0, 0.0, PLACE_CLEARANCE])
    np.testing.assert_allclose(block_position, lifted, atol=1e-12)
    assert float(quat.angle_between(block_quaternion, target_quaternion)) < 1e-9


def test_bad_demonstration_arguments(
    env14: IiwaBlockAssemblyEnv, configurations14: dict[str, np.ndarray]
) -> None:
    with pytest.raises(UnknownDemonstrationError, match="accepted: grasp, place, assembly"):
        demonstrate("wave", env14, configurations14, seed=0)
    with pytest.raises(TeachingSpecError, match="needs the configuration 'grasp'"):
        demonstrate("grasp", env14, {}, seed=0)
    with pytest.raises(TeachingSpecError, match="at least 100 Hz"):
        demonstrate("grasp", env14, configurations14, seed=0, sample_rate=50.0)
    with pytest.raises(TeachingSpecError, match="whole number"):
        demonstrate("grasp", env14, configurations14, seed=0, sample_rate=300.0)
    assert env14.loop.controller is env14.controller


# ---------------------------------------------------------------- demonstrations from physics


@pytest.mark.slow
def test_grasp_demonstration_comes_from_the_physics(
    env14: IiwaBlockAssemblyEnv,
    configurations14: dict[str, np.ndarray],
    grasp14: TeachingResult,
) -> None:
    demo = grasp14.demonstration
    rate = (len(demo) - 1) / demo.duration
    assert rate == pytest.approx(100.0)
    assert demo.joint_positions is not None and demo.gripper is not None
    start, _ = env14.scene.robot.tcp_pose(configurations14["grasp"])
    np.testing.assert_allclose(demo.position[0], start, atol=1e-3)
    lag = np.linalg.norm(demo.position - grasp14.hand_position, axis=1)
    assert float(lag.max()) < 0.02, "the arm follows the hand within 2 cm"
    assert float(lag.mean()) > 0.5e-3, "but it is not the hand's path"
    assert 3.0 < demo.duration < 8.0 and 0.10 < demo.path_length < 0.20
    assert demo.gripper[0] == GRIPPER_OPEN and demo.gripper[-1] == GRIPPER_CLOSED
    assert 3.0 < grasp14.peak_force < 30.0
    calm = grasp_demonstration(
        env14,
        configurations14,
        np.random.default_rng(0),
        style=replace(FOCUSED, tremor=0.0, rotational_tremor=0.0),
    ).demonstration
    shaky = tremor_band_rms(demo.position, rate)
    assert shaky > 50e-6, "the hand's tremor reaches the TCP"
    assert shaky > 4.0 * tremor_band_rms(calm.position, rate)
    assert tremor_band_rms(grasp14.hand_position, rate) > 2.0 * shaky, "filtered by the arm"
    assert env14.loop.controller is env14.controller
    assert not np.any(env14.data.qfrc_applied)


@pytest.mark.slow
def test_the_committed_grasp_demonstration_is_reproduced(grasp14: TeachingResult) -> None:
    """The operator's motion up to the gripper's close is reproduced within 0.2 mm (3e-5 m
    measured). The committed recording predates the pads' own stiff contact and the finger's
    damping of 150 N s/m (``hybrid_env/assets/gripper.xml``): after the close the finger
    pushes the gravity-compensated arm differently, by up to 2.1 mm; re-recording the file
    means refitting the committed DMPs from it, and every figure measured with them."""
    recorded = committed("iiwa14", "grasp")
    fresh = grasp14.demonstration
    assert len(fresh) == len(recorded)
    np.testing.assert_array_equal(fresh.gripper, recorded.gripper)
    close = int(np.flatnonzero(recorded.gripper[1:] != recorded.gripper[:-1])[0]) + 1
    np.testing.assert_allclose(fresh.position[:close], recorded.position[:close], atol=2e-4)
    np.testing.assert_allclose(fresh.position[close:], recorded.position[close:], atol=2.5e-3)


@pytest.mark.slow
def test_whole_assembly_demonstration_is_long_and_places_the_block(
    env14: IiwaBlockAssemblyEnv,
    configurations14: dict[str, np.ndarray],
    grasp14: TeachingResult,
) -> None:
    whole = demonstrate("assembly", env14, configurations14, seed=0)
    demo = whole.demonstration
    assert demo.gripper is not None
    state = demo.gripper > 0.5
    assert state[0] == bool(GRIPPER_CLOSED) and int(np.sum(state[1:] != state[:-1])) == 3
    block = env14.data.xpos[env14.scene.block_bodies[0]]
    assert float(np.linalg.norm(block - env14.scene.target_pose(0)[0])) < 0.005
    focused = grasp14.demonstration
    assert focused.duration / demo.duration < 0.3
    assert focused.path_length / demo.path_length < 0.3


@pytest.mark.parametrize("robot", ROBOT_NAMES)
def test_committed_demonstrations_and_the_setup_effort(robot: str) -> None:
    demos = {kind: committed(robot, kind) for kind in KINDS}
    for kind, demo in demos.items():
        assert (len(demo) - 1) / demo.duration >= 100.0 - 1e-9, kind
        assert demo.joint_positions is not None and demo.gripper is not None, kind
        dmp = CartesianDMP.load(ROOT / "configs" / "dmps" / robot / f"{kind}.npz")
        # the whole-assembly DMP is fitted with 6 s at rest appended (scripts/train_dmp.py)
        hold = 6.0 if kind == "assembly" else 0.0
        assert dmp.tau == pytest.approx(demo.duration + hold, abs=2e-3), kind
        np.testing.assert_allclose(dmp.goal_position, demo.position[-1], atol=1e-3)
    grasp, whole = demos["grasp"], demos["assembly"]
    assert grasp.duration / whole.duration < 0.3
    assert grasp.path_length / whole.path_length < 0.3


@pytest.mark.parametrize("robot", ROBOT_NAMES)
def test_committed_demonstrations_fit_the_work_cell(robot: str) -> None:
    env = IiwaBlockAssemblyEnv(robot=robot)
    env.reset(seed=0)
    configurations = record_demonstration.load_configurations(env.scene)
    for kind in KINDS:
        demo = committed(robot, kind)
        start, _ = env.scene.robot.tcp_pose(configurations[START_CONFIGURATIONS[kind]])
        np.testing.assert_allclose(demo.position[0], start, atol=2e-3, err_msg=kind)
    start_at(env, configurations["grasp"])
    for kind, pose in (("grasp", grasp_pose(env)), ("place", place_pose(env))):
        end = committed(robot, kind).position[-1]
        assert float(np.linalg.norm(end - pose[0])) < 0.005, kind


# ---------------------------------------------------------------- the script


@pytest.mark.slow
def test_record_script_writes_and_prints(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "grasp.npz"
    argv = ["--robot", "iiwa7", "--kind", "grasp", "--seed", "2", "--out", str(out)]
    assert record_demonstration.main(argv) == 0
    printed = capsys.readouterr().out
    demo = Demonstration.load(out)
    assert f"{len(demo)} samples (100 Hz)" in printed
    assert f"duration {demo.duration:.2f} s, path length {demo.path_length:.3f} m" in printed


def test_record_script_rejects_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    with pytest.raises(SystemExit) as usage:
        record_demonstration.main(["--kind", "wave"])
    assert usage.value.code == 2
    assert "invalid choice: 'wave'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        record_demonstration.main(["--kind", "grasp", "--seed", "-3"])
    assert "--seed: expected an integer from 0 to 4294967294, got '-3'" in capsys.readouterr().err
    missing = tmp_path / "none.yaml"
    argv = ["--kind", "grasp", "--configurations", str(missing), "--out", str(tmp_path / "d.npz")]
    with pytest.raises(SystemExit) as refused:
        record_demonstration.main(argv)
    assert refused.value.code == 2
    assert f"configuration file {missing} does not exist" in capsys.readouterr().err
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    argv = ["--kind", "grasp", "--interactive", "--out", str(tmp_path / "d.npz")]
    assert record_demonstration.main(argv) == 1
    assert "interactive teaching needs a display" in capsys.readouterr().err
    assert not (tmp_path / "d.npz").exists()


def test_interactive_keys_record_and_toggle_the_gripper(
    env14: IiwaBlockAssemblyEnv,
    configurations14: dict[str, np.ndarray],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    keys = {1: GRIPPER_KEY, 2: RECORD_KEY, 20: 65, 40: RECORD_KEY, 41: 65}
    handles = fake_viewer.install(monkeypatch, keys, frames=45)
    out = tmp_path / "taught.npz"
    messages: list[str] = []
    demo = teach_interactive(env14, configurations14["grasp"], out, report=messages.append)
    assert demo is not None and out.is_file()
    assert len(Demonstration.load(out)) == len(demo) == 38 * 16 // 10
    assert demo.gripper is not None and np.all(demo.gripper == GRIPPER_OPEN)
    assert any(message.startswith(f"wrote {out}") for message in messages)
    (handle,) = handles
    assert handle.closed and handle.cam.distance > 1.0
    shown = handle.ever_shown()
    assert "F10\nF12" in shown and "start / stop recording" in shown
    assert "recording: ON (0 s)" in shown
    final = handle.overlay()
    assert "gravity compensation: on" in final and "recording: off" in final
    # the overlay wraps long lines: a long temporary path may be split over two
    assert "gripper: open" in final and f"wrote {out}:" in final.replace("\n", "")
    assert f"{len(demo)} samples" in final
    assert env14.loop.controller is env14.controller
