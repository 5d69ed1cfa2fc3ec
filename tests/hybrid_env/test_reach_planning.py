"""Reach planning in the work cell to the stored configurations, the planning benchmark, and
the script that stores the configurations."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path

import mujoco
import numpy as np
import pytest

import benchmarks.planning
from hybrid_env.collision import WorkCellChecker, sample_free_configurations
from hybrid_env.robot import ARM_JOINTS
from hybrid_env.scene import HOME_Q, TABLE_TOP, Scene, build_scene
from scripts import store_configuration
from skills.configurations import ConfigurationStore
from skills.planning import (
    IKSolver,
    JointSpacePlanner,
    PlannerSettings,
    PlanResult,
    PlanStatus,
    TimingSettings,
)

CONFIG_DIR = Path(__file__).resolve().parents[2] / "configs" / "configurations"
GOALS = ("grasp", "assembly")
MARGIN = 0.015
DENSE_STEP = 0.005
DT = 0.001
VELOCITY_SCALE = 0.5
SETTINGS = PlannerSettings(
    planning_margin=MARGIN,
    time_limit=2.0,
    timing=TimingSettings(velocity_scale=VELOCITY_SCALE, acceleration_limit=2.0),
)


class Cell:
    """A work cell with its checker, stored configurations and planner."""

    def __init__(self, robot: str) -> None:
        self.scene = build_scene(robot=robot, n_blocks=1, block_seed=0)
        self.checker = WorkCellChecker(self.scene)
        limits = self.scene.robot.limits
        self.store = ConfigurationStore(
            CONFIG_DIR / f"{robot}.yaml", robot, ARM_JOINTS, limits.lower, limits.upper
        )
        self.planner = JointSpacePlanner(
            limits.lower, limits.upper, limits.velocity, self.checker, SETTINGS
        )


@pytest.fixture(scope="module")
def iiwa14() -> Iterator[Cell]:
    cell = Cell("iiwa14")
    yield cell
    cell.planner.close()


@pytest.fixture(scope="module")
def iiwa7() -> Iterator[Cell]:
    cell = Cell("iiwa7")
    yield cell
    cell.planner.close()


def assert_safe_reach(cell: Cell, result: PlanResult, start: np.ndarray, goal: np.ndarray) -> None:
    """Success, exact end points, a collision-free trajectory within the velocity limits."""
    assert result.status is PlanStatus.SUCCESS, result.reason
    np.testing.assert_array_equal(result.path[-1], goal)
    np.testing.assert_allclose(result.path[0], start, atol=1e-12)
    _, q, qd = result.trajectory.sample_uniform(DT)
    np.testing.assert_array_equal(q[-1], goal)
    assert np.max(np.abs(qd[-1])) == 0.0
    recheck = cell.checker.check_path(q, max_step=DENSE_STEP)
    assert recheck.collision_free, recheck.reason
    velocity_limit = VELOCITY_SCALE * cell.scene.robot.limits.velocity
    assert np.max(np.abs(qd) / velocity_limit) <= 1.001
    assert np.max(np.abs(np.diff(q, axis=0) / DT) / velocity_limit) <= 1.001


def test_stored_configurations_are_free_with_the_planning_margin(iiwa14: Cell, iiwa7: Cell) -> None:
    for cell in (iiwa14, iiwa7):
        assert cell.store.names() == ["home", "grasp", "assembly"]
        np.testing.assert_array_equal(cell.store.get("home"), HOME_Q)
        for name in GOALS:
            q = cell.store.get(name)
            assert cell.checker(q, margin=0.02), cell.checker.contacts(q, margin=0.02)
            position, _ = cell.scene.robot.tcp_pose(q)
            block = cell.scene.patch.blocks[cell.scene.patch.targets[0]]
            grasp_height = TABLE_TOP + block.height / 2.0 + block.grasp_point[2]
            assert position[2] == pytest.approx(grasp_height + 0.10, abs=1e-4)


@pytest.mark.slow
def test_fifty_random_starts_reach_grasp_and_assembly(iiwa14: Cell) -> None:
    starts = sample_free_configurations(
        iiwa14.checker, 50, np.random.default_rng(2024), margin=MARGIN
    )
    for start in starts:
        for name in GOALS:
            goal = iiwa14.store.get(name)
            result = iiwa14.planner.plan(start, goal)
            assert result.planning_margin == MARGIN, result.reason
            assert_safe_reach(iiwa14, result, start, goal)


def test_iiwa7_reaches_from_a_few_random_starts(iiwa7: Cell) -> None:
    starts = sample_free_configurations(iiwa7.checker, 4, np.random.default_rng(7), margin=MARGIN)
    for start in starts:
        for name in GOALS:
            goal = iiwa7.store.get(name)
            assert_safe_reach(iiwa7, iiwa7.planner.plan(start, goal), start, goal)


def test_goal_in_collision_fails_at_once_with_the_reason(iiwa14: Cell) -> None:
    into_table = np.array([0.0, 1.2, 0.0, -1.4, 0.0, 1.14, 0.0])
    began = time.perf_counter()
    result = iiwa14.planner.plan(HOME_Q, into_table)
    assert time.perf_counter() - began < SETTINGS.time_limit
    assert result.status is PlanStatus.GOAL_IN_COLLISION
    assert "goal in collision" in result.reason and result.trajectory is None
    contacts = iiwa14.checker.contacts(into_table)
    assert contacts and contacts[0].second == "table"


def test_goal_out_of_reach_is_reported(iiwa14: Cell) -> None:
    """No configuration puts the TCP 2 m from the base: the IK says so, quickly."""
    solver = IKSolver(iiwa14.scene.robot.model, iiwa14.scene.robot.tcp_frame, rest=HOME_Q)
    began = time.perf_counter()
    result = solver.solve_pose(
        np.array([2.0, 0.0, TABLE_TOP + 0.3]), np.array([0.0, 1.0, 0.0, 0.0]), HOME_Q
    )
    assert time.perf_counter() - began < SETTINGS.time_limit
    assert not result.success and "out of reach" in result.reason
    assert result.position_error > 0.5


def test_planning_benchmark_quick_run(tmp_path: Path) -> None:
    out = tmp_path / "planning.json"
    report = benchmarks.planning.main(["--quick", "--json", str(out)])
    written = json.loads(out.read_text())
    assert written == json.loads(json.dumps(report))
    assert written["benchmark"] == "planning" and written["robot"] == "iiwa14"
    assert set(written["planners"]) == {"RRTConnect", "BITstar", "PRMstar"}
    for row in written["planners"].values():
        assert row["dense_check_collisions"] == 0
        assert row["success_rate"] == 1.0 and row["queries"] == 6
        for stage in ("planning", "simplification", "time_parameterisation", "total"):
            assert set(row[stage]) == {"median_ms", "p90_ms"}
            assert 0.0 <= row[stage]["median_ms"] <= row[stage]["p90_ms"]
    checks = written["validity_check_us"]
    assert checks["margin_0"] > 0.0 and checks["planning_margin"] > 0.0
    assert set(written["goal"]) == {"rrtconnect_total_median_ms", "limit_ms", "met"}


@pytest.fixture(scope="module")
def scene14() -> Scene:
    return build_scene(robot="iiwa14", n_blocks=1, block_seed=0)


def run_script(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    status = store_configuration.main(args)
    captured = capsys.readouterr()
    return status, captured.out, captured.err


@pytest.mark.parametrize("robot", ["iiwa14", "iiwa7"])
def test_presets_reproduce_the_committed_files(
    robot: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / f"{robot}.yaml"
    for name in ("home", "grasp", "assembly"):
        args = ["--robot", robot, "--file", str(path), "--preset", name]
        status, out, _ = run_script(args, capsys)
        assert status == 0 and f"stored {name!r}" in out
    scene = build_scene(robot=robot, n_blocks=1, block_seed=0)
    limits = scene.robot.limits
    fresh = ConfigurationStore(path, robot, ARM_JOINTS, limits.lower, limits.upper)
    committed = ConfigurationStore(
        CONFIG_DIR / f"{robot}.yaml", robot, ARM_JOINTS, limits.lower, limits.upper
    )
    assert fresh.names() == committed.names()
    for name in committed.names():
        np.testing.assert_allclose(fresh.get(name), committed.get(name), atol=1e-6)


def test_script_stores_lists_and_removes(
    scene14: Scene, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = str(tmp_path / "cell.yaml")
    q = [0.1, 0.6, 0.0, -1.4, 0.0, 1.1, 0.2]
    status, out, _ = run_script(["above", "--file", path, "--joints", *map(str, q)], capsys)
    assert status == 0 and "stored 'above'" in out and "0.100000" in out
    position, quaternion = scene14.robot.tcp_pose(np.array(q))
    pose = [*position, *quaternion]
    status, out, _ = run_script(["by_pose", "--file", path, "--tcp-pose", *map(str, pose)], capsys)
    assert status == 0 and "stored 'by_pose'" in out
    limits = scene14.robot.limits
    stored = ConfigurationStore(path, "iiwa14", ARM_JOINTS, limits.lower, limits.upper)
    reached, _ = scene14.robot.tcp_pose(stored.get("by_pose"))
    np.testing.assert_allclose(reached, position, atol=1e-4)
    status, out, _ = run_script(["--list", "--file", path], capsys)
    assert status == 0 and out.startswith("above: [0.100000") and "by_pose: [" in out
    status, out, _ = run_script(["--remove", "above", "--file", path], capsys)
    assert status == 0 and "removed 'above'" in out
    stored.reload()
    assert stored.names() == ["by_pose"]


def test_script_rejects_bad_input_and_leaves_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "cell.yaml"
    assert run_script(["home", "--file", str(path), "--preset", "home"], capsys)[0] == 0
    before = path.read_bytes()
    into_table = ["0", "1.2", "0", "-1.4", "0", "1.14", "0"]
    far = ["2.0", "0", "1.0", "0", "1", "0", "0"]
    rejected = {
        "collides with the work cell": ["bad", "--joints", *into_table],
        "outside the joint limits": ["bad", "--joints", "4", "0", "0", "0", "0", "0", "0"],
        "out of reach": ["bad", "--tcp-pose", *far],
        "quaternion has norm 0": ["bad", "--tcp-pose", "0.5", "0", "1", "0", "0", "0", "0"],
        "not usable as a Python identifier": ["2bad", "--preset", "home"],
        "unknown configuration 'missing'": ["--remove", "missing"],
    }
    for message, args in rejected.items():
        status, out, err = run_script([*args, "--file", str(path)], capsys)
        assert status == 1 and message in err and err.startswith("error: "), (message, err)
        assert path.read_bytes() == before
    status, out, _ = run_script(
        ["bad", "--joints", *into_table, "--allow-collision", "--file", str(path)], capsys
    )
    assert status == 0 and "stored 'bad'" in out
    with pytest.raises(SystemExit) as usage:
        store_configuration.main(["bad", "--joints", "0", "0", "--file", str(path)])
    assert usage.value.code == 2
    with pytest.raises(SystemExit) as usage:
        store_configuration.main(["bad", "--joints", "nan", *into_table[1:], "--file", str(path)])
    assert usage.value.code == 2
    assert "--joints: expected a finite number (rad), got 'nan'" in capsys.readouterr().err
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(SystemExit) as headless:
        store_configuration.main(["bad", "--file", str(path)])
    assert headless.value.code == 2
    assert "no display for the interactive mode" in capsys.readouterr().err


def test_gravity_compensation_holds_the_arm_and_lets_it_be_pushed(scene14: Scene) -> None:
    """The interactive mode's torques: the arm floats where it is left, and moves when pushed."""
    model = scene14.model
    data = mujoco.MjData(model)
    start = np.array([-0.7, 0.75, 0.35, -1.8, -0.4, 0.7, -1.8])
    scene14.reset(data, start)
    compensation = store_configuration.GravityCompensation(scene14)

    def step(count: int) -> None:
        for _ in range(count):
            q, qd = data.qpos[scene14.arm_qpos], data.qvel[scene14.arm_dof]
            data.ctrl[scene14.arm_actuators] = compensation.torque(q, qd)
            mujoco.mj_step(model, data)

    step(500)
    assert np.max(np.abs(data.qpos[scene14.arm_qpos] - start)) < 1e-3
    data.xfrc_applied[model.body("robot/link7").id, :3] = [0.0, 0.0, 20.0]
    step(300)
    assert np.max(np.abs(data.qpos[scene14.arm_qpos] - start)) > 0.05
