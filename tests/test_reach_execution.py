"""Reaches planned in the work cell and executed in the simulator through the impedance
controller, the published position-only finding, the failure reports, and ``scripts.move_to``.

Frames and units: world frame; metres, radians, seconds.
"""

from __future__ import annotations

import io
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import gymnasium
import imageio.v3 as iio
import mujoco
import numpy as np
import pytest

from hybrid_env.collision import PathCheck, WorkCellChecker, sample_free_configurations
from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
from hybrid_env.reach import ReachOutcome, follow_trajectory
from hybrid_env.robot import ARM_JOINTS
from hybrid_env.scene import HOME_Q, TABLE_TOP
from hybrid_env.teaching.recording import start_at
from scripts import move_to
from skills import spatial
from skills.configurations import ConfigurationStore
from skills.planning import IKSolver, JointSpacePlanner, PlannerSettings, PlanStatus

pytestmark = pytest.mark.slow

CONFIG_FILE = Path(__file__).resolve().parents[1] / "configs" / "configurations" / "iiwa14.yaml"
GOALS = ("grasp", "assembly")
START_COUNT = 50
START_MARGIN = 0.02
DENSE_STEP = 0.005
DT = 0.001
SETTINGS = PlannerSettings(planning_margin=0.015, time_limit=1.0)
OFFSET = np.array([0.16, 0.0, 0.0])
"""The position-only goal's offset (m, world) from the stored grasp pose's TCP position."""


class Cell:
    """The simulated iiwa 14 with its checker, planner and stored configurations."""

    def __init__(self) -> None:
        env = gymnasium.make("hybrid_env/IiwaBlockAssembly-v0", robot="iiwa14").unwrapped
        assert isinstance(env, IiwaBlockAssemblyEnv)
        env.reset(seed=0)
        self.env = env
        self.robot = env.scene.robot
        self.checker = WorkCellChecker(env.scene)
        limits = self.robot.limits
        self.store = ConfigurationStore(
            CONFIG_FILE, "iiwa14", ARM_JOINTS, limits.lower, limits.upper
        )
        self.planner = JointSpacePlanner(
            limits.lower, limits.upper, limits.velocity, self.checker, SETTINGS
        )

    def reach(self, start: np.ndarray, goal: np.ndarray) -> ReachOutcome:
        """Rest the arm at ``start``, plan to ``goal`` and execute it (rad)."""
        start_at(self.env, start)
        result = self.planner.plan(start, goal)
        assert result.trajectory is not None, f"{result.status.value}: {result.reason}"
        return follow_trajectory(self.env, result.trajectory)

    def close(self) -> None:
        self.planner.close()
        self.env.close()


@pytest.fixture(scope="module")
def cell() -> Iterator[Cell]:
    made = Cell()
    yield made
    made.close()


@dataclass(frozen=True)
class Trial:
    """One reach from a random start: the goal's name, the planned and the executed motion."""

    name: str
    planned: np.ndarray
    outcome: ReachOutcome
    recheck: PathCheck

    @property
    def crosses_elbow_singularity(self) -> bool:
        """Whether the planned joint path changes the sign of joint 4 (the elbow, q4 = 0)."""
        return bool(np.any(np.diff(np.sign(self.planned[:, 3])) != 0))


@pytest.fixture(scope="module")
def trials(cell: Cell) -> list[Trial]:
    """50 collision-free random starts (0.02 m clearance), alternating goals: even starts go to
    ``grasp``, odd ones to ``assembly`` (25 each), each executed in the simulator and its
    executed joint path re-checked densely (0.005 rad)."""
    starts = sample_free_configurations(
        cell.checker, START_COUNT, np.random.default_rng(2024), margin=START_MARGIN
    )
    found = []
    for index, start in enumerate(starts):
        name = GOALS[index % 2]
        start_at(cell.env, start)
        result = cell.planner.plan(start, cell.store.get(name))
        assert result.trajectory is not None, (index, result.status.value, result.reason)
        outcome = follow_trajectory(cell.env, result.trajectory)
        recheck = cell.checker.check_path(outcome.joint_path, max_step=DENSE_STEP)
        found.append(Trial(name, result.trajectory.sample_uniform(DT)[1], outcome, recheck))
    return found


def meets_every_requirement(trial: Trial) -> bool:
    """Settled within 0.01 rad, collision-free when re-checked, within the velocity limits."""
    outcome = trial.outcome
    return (
        outcome.success
        and outcome.final_joint_error < 0.01
        and trial.recheck.collision_free
        and outcome.peak_velocity_ratio <= 1.0
    )


def test_fifty_random_starts_reach_the_stored_goals_in_the_simulator(trials: list[Trial]) -> None:
    """Every reach settles within 0.01 rad, its executed path is collision free on the dense
    re-check and within the joint velocity limits. Paths through the elbow or wrist singularity
    are followed by the joint impedance controller (see :mod:`hybrid_env.reach`)."""
    failed = [i for i, trial in enumerate(trials) if not meets_every_requirement(trial)]
    print(
        f"\n{len(trials)} reaches: {len(trials) - len(failed)} meet every requirement; worst final "
        f"joint error {max(t.outcome.final_joint_error for t in trials):.5f} rad, worst peak "
        f"joint speed / limit {max(t.outcome.peak_velocity_ratio for t in trials):.3f}; "
        f"{sum(t.outcome.joint_space for t in trials)} followed in joint space"
    )
    assert not failed, [(i, trials[i].name, trials[i].outcome.reason) for i in failed]
    singular = [t for t in trials if t.crosses_elbow_singularity]
    assert all(t.outcome.joint_space for t in singular)


def test_position_only_goal_ends_in_the_default_orientation(cell: Cell) -> None:
    """The published finding: a goal given as a position only (16 cm along +x from the stored
    grasp pose's TCP) is reached, but in the orientation the IK's descent from ``HOME_Q`` ends
    in, not the grasp orientation."""
    grasp_position, grasp_quat = cell.robot.tcp_pose(cell.store.get("grasp"))
    target = grasp_position + OFFSET
    solver = IKSolver(cell.robot.model, cell.robot.tcp_frame, rest=HOME_Q)
    ik = solver.solve_position(target, HOME_Q)
    assert ik.success, ik.reason
    outcome = cell.reach(HOME_Q, ik.q)
    assert outcome.success, outcome.reason
    data, site = cell.env.data, cell.env.scene.tcp_site
    reached = data.site_xpos[site].copy()
    reached_quat = np.empty(4)
    mujoco.mju_mat2Quat(reached_quat, data.site_xmat[site])
    distance = float(np.linalg.norm(reached - target))
    angle = math.degrees(float(spatial.angle_between(reached_quat, grasp_quat)))
    print(f"\nposition-only goal: TCP within {1e3 * distance:.2f} mm, {angle:.1f} deg from grasp")
    assert distance < 0.005
    assert angle > 10.0


def test_goal_in_collision_and_out_of_reach_are_reported(cell: Cell) -> None:
    below_table = np.array([0.0, 1.2, 0.0, -1.4, 0.0, 1.14, 0.0])
    assert cell.robot.tcp_pose(below_table)[0][2] < TABLE_TOP
    began = time.perf_counter()
    result = cell.planner.plan(HOME_Q, below_table)
    assert time.perf_counter() - began < SETTINGS.time_limit
    assert result.status is PlanStatus.GOAL_IN_COLLISION
    assert "goal in collision" in result.reason and result.trajectory is None
    solver = IKSolver(cell.robot.model, cell.robot.tcp_frame, rest=HOME_Q)
    far = cell.robot.tcp_pose(HOME_Q)[0] + np.array([2.0, 0.0, 0.0])
    ik = solver.solve_position(far, HOME_Q)
    assert not ik.success and ik.reason
    assert ik.position_error > 0.5


def test_move_to_writes_a_video(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    video = tmp_path / "reach.mp4"
    assert move_to.main(["grasp", "--video", str(video)]) == 0
    out = capsys.readouterr().out
    assert "plan: success" in out and "execution: success" in out and "final joint error" in out
    assert video.stat().st_size > 10_000
    frames = sum(1 for _ in iio.imiter(video, plugin="FFMPEG"))
    assert frames >= 10
    assert [p.name for p in tmp_path.iterdir()] == ["reach.mp4"]


def test_move_to_rejects_an_unknown_name(capsys: pytest.CaptureFixture[str]) -> None:
    assert move_to.main(["nosuchname"]) == 1
    err = capsys.readouterr().err
    assert "unknown goal configuration 'nosuchname'" in err
    assert "valid names: home, grasp, assembly" in err


def test_move_to_asks_for_the_name_until_it_is_valid(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr("sys.stdin", io.StringIO("bogus\ngrasp\n"))
    assert move_to.main([]) == 0
    out = capsys.readouterr().out
    assert out.startswith("configurations: home, grasp, assembly")
    assert "unknown configuration 'bogus'; valid names: home, grasp, assembly" in out
    assert "home -> grasp" in out and "execution: success" in out
    monkeypatch.setattr("sys.stdin", io.StringIO("bogus\n"))
    assert move_to.main([]) == 1
    assert "no configuration name given (end of input)" in capsys.readouterr().err
