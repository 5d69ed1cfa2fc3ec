"""Tests of scripts.move_to at the desk: a configuration taught by dragging the arm (stored
headless, as the drag leaves it) is reached, where the Cartesian controller alone does not
settle; the viewer shows the route and the outcome; ``--help`` is complete.

Frames and units: radians, seconds.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import fake_viewer
import mujoco
import numpy as np
import pytest

from hybrid_env.reach import follow_trajectory
from hybrid_env.scene import HOME_Q, build_scene
from hybrid_env.teaching import start_at
from hybrid_env.viewer import FramePacer
from scripts import move_to, store_configuration

ROOT = Path(__file__).resolve().parents[2]
DRAG_RELEASE = np.array([-1.05, 1.3, -0.4, -0.3, 0.03, 1.2, 0.0])
"""Where the hand lets go of the arm (rad): the elbow nearly stretched, as a drag often leaves
it."""
DRAG_RELEASE_SPEED = np.array([0.0, 0.05, 0.0, 0.05, 0.0, 0.0, 0.0])
"""The joint speeds (rad/s) the arm still has when let go."""
SETTLE_STEPS = 4000
"""Physics steps (1 ms) the released arm floats in gravity compensation until it rests."""


def dragged_configuration() -> np.ndarray:
    """The joints (rad) an arm released at :data:`DRAG_RELEASE` comes to rest at in
    ``store_configuration``'s gravity-compensation mode."""
    scene = build_scene(robot="iiwa14", n_blocks=1, block_seed=0)
    model, data = scene.model, mujoco.MjData(scene.model)
    scene.reset(data, DRAG_RELEASE)
    data.qvel[scene.arm_dof] = DRAG_RELEASE_SPEED
    compensation = store_configuration.GravityCompensation(scene)
    for _ in range(SETTLE_STEPS):
        q, qd = data.qpos[scene.arm_qpos], data.qvel[scene.arm_dof]
        data.ctrl[scene.arm_actuators] = compensation.torque(q, qd)
        mujoco.mj_step(model, data)
    assert np.max(np.abs(data.qvel[scene.arm_dof])) < 0.01
    return data.qpos[scene.arm_qpos].copy()


@pytest.fixture(scope="module")
def taught() -> np.ndarray:
    return dragged_configuration()


@pytest.mark.slow
def test_a_configuration_taught_by_dragging_is_reached(taught: np.ndarray, tmp_path: Path) -> None:
    path = tmp_path / "iiwa14.yaml"
    joints = [repr(float(v)) for v in taught]
    assert store_configuration.main(["taught", "--joints", *joints, "--file", str(path)]) == 0
    command = [sys.executable, "-m", "scripts.move_to", "taught", "--file", str(path)]
    env = {**os.environ, "MUJOCO_GL": "egl"}
    done = subprocess.run(
        [*command, "--seed", "3"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert "execution: success: reached the goal within" in done.stdout
    error = re.search(r"final joint error: ([0-9.]+) rad", done.stdout)
    assert error is not None and float(error.group(1)) < 0.01


@pytest.mark.slow
def test_the_cartesian_controller_alone_leaves_the_elbow_off(taught: np.ndarray) -> None:
    """Why move_to holds the goal with the joint impedance controller."""
    env = move_to.make_env("iiwa14", 3)
    try:
        start_at(env, HOME_Q)
        result = move_to.plan(env, HOME_Q, taught)
        assert result.trajectory is not None
        outcome = follow_trajectory(env, result.trajectory, hold="path")
    finally:
        env.close()
    assert not outcome.success and not outcome.joint_space
    assert "did not settle within 0.01 rad" in outcome.reason
    off = np.abs(outcome.joint_path[-1] - taught)
    assert off.max() > 0.05 and int(np.argmax(off)) == 3


@pytest.mark.slow
def test_the_viewer_shows_the_route_then_the_outcome(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(FramePacer, "wait", lambda self: None)
    handles = fake_viewer.install(monkeypatch, keys={}, frames=400)
    assert move_to.main(["grasp", "--viewer"]) == 0
    assert "execution: success" in capsys.readouterr().out
    (handle,) = handles
    assert handle.closed and handle.frame == 400
    assert "move_to home -> grasp" in handle.overlay()
    assert "reaching home -> grasp" in handle.ever_shown()
    final = handle.overlay()
    assert "execution: success: reached the goal within" in final
    assert "final joint error:" in final and "holding the goal" in final


def test_help_shows_the_usage_the_settling_and_the_viewer_keys(
    capsys: pytest.CaptureFixture[str],
) -> None:
    with pytest.raises(SystemExit) as done:
        move_to.main(["--help"])
    assert done.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith("usage: python -m scripts.move_to")
    for expected in (
        "within 0.01 rad of the goal and slower than\n0.05 rad/s",
        "joint impedance controller holds the goal",
        "close the window, or Ctrl + Q",
        "--video PATH.mp4",
        "{iiwa7,iiwa14}",
        "(default: home)",
        "Exit status",
    ):
        assert expected in text, expected
