"""Tests of the fine skill: the DMP trained from the recorded grasp demonstration
(scripts.train_dmp), rolled out and executed closed loop in the simulator (hybrid_env.fine), on
the demonstrated goal and on goals moved 16 cm and 40 cm along x with the demonstrated goal
orientation (published Figs. 6 and 7)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pytest

from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
from hybrid_env.fine import run_dmp
from hybrid_env.grasping import APPROACH_HEIGHT
from hybrid_env.robot import GRIPPER_OPEN
from hybrid_env.teaching.recording import start_at
from scripts import record_demonstration, train_dmp
from skills import spatial as quat
from skills.demonstrations import Demonstration
from skills.dmp import CartesianDMP
from skills.planning import IKSolver

ROOT = Path(__file__).resolve().parents[2]
DT = 1e-3
SHIFTS = (0.16, 0.40, -0.40)
"""Goal shifts (m) along x; the published experiments moved the goal by 16 and 40 cm."""
POSITION_TOLERANCE = 0.003
ORIENTATION_TOLERANCE = math.radians(2.0)


@pytest.fixture(scope="module")
def demonstration() -> Demonstration:
    return Demonstration.load(ROOT / "configs" / "demonstrations" / "iiwa14" / "grasp.npz")


@pytest.fixture(scope="module")
def dmp(demonstration: Demonstration) -> CartesianDMP:
    # the committed DMPs were fitted unfiltered (scripts/train_dmp.py)
    return train_dmp.train(demonstration, cutoff_hz=None)


@pytest.fixture(scope="module")
def env() -> IiwaBlockAssemblyEnv:
    env = IiwaBlockAssemblyEnv(robot="iiwa14")
    env.reset(seed=0)
    return env


@pytest.fixture(scope="module")
def grasp_q(env: IiwaBlockAssemblyEnv) -> np.ndarray:
    return record_demonstration.load_configurations(env.scene)["grasp"]


def test_trained_dmp_is_the_committed_one_and_reproduces_the_demonstration(
    dmp: CartesianDMP, demonstration: Demonstration
) -> None:
    stored = CartesianDMP.load(ROOT / "configs" / "dmps" / "iiwa14" / "grasp.npz")
    np.testing.assert_allclose(dmp.weights, stored.weights, rtol=1e-9, atol=1e-12)
    assert dmp.n_basis == 15 and dmp.tau == pytest.approx(demonstration.duration, abs=DT)
    error = train_dmp.reproduction_error(dmp, demonstration)
    assert error.position_mean < 1e-3 and error.position_max < 3e-3
    assert error.orientation_max < math.radians(1.0)


@pytest.mark.parametrize("shift", (0.0, *SHIFTS))
def test_rollout_reaches_a_moved_goal_with_the_demonstrated_orientation(
    dmp: CartesianDMP, shift: float
) -> None:
    goal = dmp.goal_position + np.array([shift, 0.0, 0.0])
    _, position, attitude = dmp.rollout(DT, goal_position=goal, duration=2.0 * dmp.tau)
    assert float(np.linalg.norm(position[-1] - goal)) < POSITION_TOLERANCE
    assert float(quat.angle_between(attitude[-1], dmp.goal_quaternion)) < ORIENTATION_TOLERANCE


def test_moved_goals_are_within_reach(env: IiwaBlockAssemblyEnv, grasp_q: np.ndarray) -> None:
    robot = env.scene.robot
    solver = IKSolver(robot.model, robot.tcp_frame, rest=grasp_q)
    goal, attitude = robot.tcp_pose(grasp_q)
    goal = goal - np.array([0.0, 0.0, APPROACH_HEIGHT])
    for shift in SHIFTS:
        result = solver.solve_pose(goal + np.array([shift, 0.0, 0.0]), attitude, grasp_q)
        assert result.success, (shift, result.reason)


def run_from_grasp(
    env: IiwaBlockAssemblyEnv, grasp_q: np.ndarray, dmp: CartesianDMP, shift: float, *, block: bool
) -> tuple[float, float, float]:
    """Run the DMP from the ``grasp`` configuration (gripper open) to its goal moved ``shift``
    along x, with the feeder block moved along (``block``) or left where it was demonstrated.

    Returns:
        TCP position error (m) and angle (rad) to the moved goal and the demonstrated goal
        orientation, and how far (m) the block was pushed on the way.
    """
    scene = env.scene
    home = np.array(scene.config.feeder_position)
    offset = np.array([shift if block else 0.0, 0.0])
    scene.move_layout(home + offset, scene.assembly_xy)
    try:
        start_at(env, grasp_q)
        env.data.ctrl[scene.gripper_actuator] = GRIPPER_OPEN
        for _ in range(500):
            env.physics_step()
        before = env.data.xpos[scene.block_bodies[0]].copy()
        goal = dmp.goal_position + np.array([shift, 0.0, 0.0])
        outcome = run_dmp(env, dmp, goal)
        pushed = float(np.linalg.norm(env.data.xpos[scene.block_bodies[0]] - before))
    finally:
        scene.move_layout(home, scene.assembly_xy)
    assert outcome.success, outcome.reason
    angle = float(quat.angle_between(outcome.tcp_quaternions[-1], dmp.goal_quaternion))
    return float(np.linalg.norm(outcome.tcp_positions[-1] - goal)), angle, pushed


@pytest.mark.slow
@pytest.mark.parametrize(
    ("shift", "block"),
    [(0.0, True), (0.16, True), (0.40, False), (-0.40, True)],
    ids=["demonstrated", "block_16cm", "free_40cm", "block_minus_40cm"],
)
def test_executed_dmp_reaches_the_goal_with_the_demonstrated_orientation(
    env: IiwaBlockAssemblyEnv, grasp_q: np.ndarray, dmp: CartesianDMP, shift: float, block: bool
) -> None:
    position_error, angle, pushed = run_from_grasp(env, grasp_q, dmp, shift, block=block)
    assert position_error < POSITION_TOLERANCE
    assert angle < ORIENTATION_TOLERANCE
    if block:
        assert pushed < 1e-3, "the fingers go down beside the block"


@pytest.mark.slow
def test_train_script_writes_and_reports(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source = ROOT / "configs" / "demonstrations" / "iiwa14" / "place.npz"
    out = tmp_path / "place_dmp.npz"
    argv = ["--demonstration", str(source), "--out", str(out), "--n-basis", "15"]
    assert train_dmp.main(argv) == 0
    printed = capsys.readouterr().out
    dmp = CartesianDMP.load(out)
    error = train_dmp.reproduction_error(dmp, Demonstration.load(source))
    assert f"position mean {error.position_mean * 1e3:.2f} mm" in printed
    assert f"max {math.degrees(error.orientation_max):.2f} deg" in printed
    assert "position error at the gripper events (mm)" in printed


def test_train_script_rejects_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "none.npz"
    with pytest.raises(SystemExit) as refused:
        train_dmp.main(["--demonstration", str(missing), "--out", str(tmp_path / "o.npz")])
    assert refused.value.code == 2
    assert f"demonstration file {missing} does not exist" in capsys.readouterr().err
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(b"not an npz")
    with pytest.raises(SystemExit) as refused:
        train_dmp.main(["--demonstration", str(corrupt), "--out", str(tmp_path / "o.npz")])
    assert refused.value.code == 2
    assert "unreadable as npz" in capsys.readouterr().err
    with pytest.raises(SystemExit) as usage:
        train_dmp.main(["--kind", "wave"])
    assert usage.value.code == 2
    with pytest.raises(SystemExit):
        train_dmp.main(
            ["--demonstration", str(ROOT / "configs" / "demonstrations" / "iiwa14" / "place.npz")]
        )
    assert "give --kind, or both --demonstration and --out" in capsys.readouterr().err
    assert not (tmp_path / "o.npz").exists()


def test_train_script_cutoff_accepts_a_frequency_or_none() -> None:
    assert train_dmp.cutoff("none") is None and train_dmp.cutoff(" None ") is None
    assert train_dmp.cutoff("12.5") == 12.5
    for bad in ("0", "-3", "nan", "off"):
        with pytest.raises(
            argparse.ArgumentTypeError, match=r"expected a finite number > 0 \(Hz\)"
        ):
            train_dmp.cutoff(bad)
