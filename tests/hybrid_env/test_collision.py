"""The work-cell collision checker: known collisions, margin semantics, held blocks, self-collision,
dense path checks, following the scene's layout, and input validation."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from hybrid_env.collision import (
    CollisionCheckError,
    FingerOpeningError,
    JointInputError,
    MarginError,
    PoseError,
    WorkCellChecker,
    sample_free_configurations,
)
from hybrid_env.errors import HybridEnvError, UnknownBlockError
from hybrid_env.grasping import block_pose_in_tcp, grasp_tcp_in_block, nominal_block_pose_in_tcp
from hybrid_env.scene import HOME_Q, TABLE_TOP, TABLE_X, TABLE_Y, Scene, build_scene
from skills.planning import IKSolver

DOWN = np.array([0.0, 1.0, 0.0, 0.0])
"""TCP orientation Rx(π): gripper pointing down (w, x, y, z)."""
OPEN_SPOT = np.array([0.62, 0.0])
"""(x, y) on the table away from the feeder and the assembly site (m)."""
INTO_TABLE = np.array([0.0, 1.2, 0.0, -1.4, 0.0, 1.14, 0.0])
"""HOME_Q with the shoulder lowered until the TCP is 2.6 cm below the table top."""
FOLDED = np.array([2.9, 1.5, 0.0, -2.09, 0.0, 1.5, 0.0])
"""The arm folded back over its base, the gripper inside link0."""


@pytest.fixture(scope="module")
def scene() -> Scene:
    return build_scene(robot="iiwa14", n_blocks=2, block_seed=0)


@pytest.fixture
def checker(scene: Scene) -> WorkCellChecker:
    return WorkCellChecker(scene)


@pytest.fixture(scope="module")
def solver(scene: Scene) -> IKSolver:
    return IKSolver(scene.robot.model, scene.robot.tcp_frame, rest=HOME_Q)


def above_table(solver: IKSolver, height: float) -> np.ndarray:
    """The gripper pointing down with the TCP ``height`` (m) above the table at OPEN_SPOT."""
    result = solver.solve_pose(np.array([*OPEN_SPOT, TABLE_TOP + height]), DOWN, HOME_Q)
    assert result.success, result.reason
    return result.q


def lowest_gripper_clearance(scene: Scene, q: np.ndarray) -> float:
    """Smallest distance (m) of a gripper geom to the table, independently of the checker."""
    data = mujoco.MjData(scene.model)
    scene.reset(data, q)
    table = scene.model.geom("table").id
    gripper = [g for g in scene.robot_geoms if "gripper" in scene.model.geom(g).name]
    return min(mujoco.mj_geomDistance(scene.model, data, g, table, 0.1, None) for g in gripper)


def test_home_is_free_and_the_arm_in_the_table_collides(
    scene: Scene, checker: WorkCellChecker
) -> None:
    assert checker(HOME_Q) and checker(HOME_Q, margin=0.02)
    assert checker.contacts(HOME_Q, margin=0.02) == []
    assert scene.robot.tcp_pose(INTO_TABLE)[0][2] < TABLE_TOP
    assert not checker(INTO_TABLE)
    contacts = checker.contacts(INTO_TABLE)
    assert contacts and all(c.second == "table" and not c.self_collision for c in contacts)
    assert all(c.first.startswith("robot/gripper/") for c in contacts)
    assert contacts == sorted(contacts, key=lambda c: c.distance) and contacts[0].distance < 0
    assert "collision robot/gripper/" in str(contacts[0]) and "/ table at -" in str(contacts[0])


def test_margin_applies_to_the_environment(
    scene: Scene, checker: WorkCellChecker, solver: IKSolver
) -> None:
    """The fingertips sit 1.5 cm below the TCP: a TCP 3 cm up leaves the gripper ~1.5 cm clear."""
    q = above_table(solver, 0.03)
    clearance = lowest_gripper_clearance(scene, q)
    assert 0.013 < clearance < 0.017
    assert checker(q) and checker(q, margin=0.01)
    assert not checker(q, margin=0.02)
    near = checker.contacts(q, margin=0.02)
    assert near and all(c.second == "table" for c in near)
    assert min(c.distance for c in near) == pytest.approx(clearance, abs=1e-4)
    assert checker(q), "a margin-0 check after a margin check uses margin 0 again"


def test_self_collision_pairs_only_must_not_penetrate(
    scene: Scene, checker: WorkCellChecker
) -> None:
    """Folded back over its base the gripper enters link0 (and the table the base stands on)."""
    assert not checker(FOLDED)
    contacts = checker.contacts(FOLDED)
    own = [c for c in contacts if c.self_collision]
    assert own and all(c.second == "table" for c in contacts if not c.self_collision)
    assert {c.first for c in own} | {c.second for c in own} >= {
        "robot/link0_col",
        "robot/gripper/movable_finger",
    }
    # the wrist bent to joint 6's limit leaves the flange clear of link5
    wrist = HOME_Q.copy()
    wrist[5] = scene.robot.limits.upper[5]
    assert checker(wrist) and not checker.contacts(wrist)
    # neighbouring links closer than the margin do not count: link5 and link7 are 14 mm apart
    assert checker(wrist, margin=0.05)
    # the physics model agrees that the folded arm touches itself
    data = mujoco.MjData(scene.model)
    scene.reset(data, FOLDED)
    names = {scene.model.geom(int(g)).name for g in data.contact.geom.ravel()}
    assert "robot/link0_col" in names


def test_held_block_collides_with_the_table_when_lowered_through_it(
    scene: Scene, checker: WorkCellChecker, solver: IKSolver
) -> None:
    """The held block hangs 2 cm below the TCP, the fingertips 1.5 cm: at 1.7 cm only the block
    is in the table."""
    high, low = above_table(solver, 0.10), above_table(solver, 0.017)
    assert checker(high) and checker(low)
    checker.hold(0)
    assert checker.held_block == 0
    assert checker(high, margin=0.02)
    assert not checker(low)
    contacts = checker.contacts(low)
    assert {(c.first, c.second) for c in contacts} == {("block_0", "table")}
    path = checker.check_path(np.array([high, low]))
    assert not path.collision_free and path.waypoint == 0
    assert path.contacts and path.contacts[0].first == "block_0"
    assert "collision after waypoint 0: collision block_0 / table" in path.reason
    checker.release()
    assert checker.held_block is None
    # released, the block stays where the last check put it (in the table) and is an obstacle
    assert {c.second for c in checker.contacts(low)} == {"block_0"}
    checker.sync()
    assert checker(low) and checker(HOME_Q)


def test_held_block_moves_with_the_tcp(scene: Scene, checker: WorkCellChecker) -> None:
    """A block held at its nominal pose sits, after a check, where TCP ∘ pose puts it."""
    q = np.array([0.3, 0.7, 0.2, -1.6, -0.2, 0.8, -0.4])
    checker.hold(1)
    assert checker(q)
    position, quaternion = scene.robot.tcp_pose(q)
    expected_position, expected_quat = np.empty(3), np.empty(4)
    offset, rotation = nominal_block_pose_in_tcp(scene, 1)
    mujoco.mju_mulPose(expected_position, expected_quat, position, quaternion, offset, rotation)
    adr = scene.block_qpos[1]
    qpos = checker.data.qpos
    np.testing.assert_allclose(qpos[adr : adr + 3], expected_position, atol=1e-9)
    assert abs(abs(float(np.dot(qpos[adr + 3 : adr + 7], expected_quat))) - 1.0) < 1e-9


def test_grasp_poses_compose(scene: Scene, solver: IKSolver) -> None:
    """In the env, the TCP at a feeder block's grasp sees the block at the inverse pose."""
    block_position, block_quat = scene.feeder_pose(0)
    tcp_position, tcp_quat = np.empty(3), np.empty(4)
    offset, rotation = grasp_tcp_in_block(scene, 0)
    mujoco.mju_mulPose(tcp_position, tcp_quat, block_position, block_quat, offset, rotation)
    result = solver.solve_pose(tcp_position, tcp_quat, HOME_Q)
    assert result.success, result.reason
    data = mujoco.MjData(scene.model)
    scene.reset(data, result.q)
    position, quat = block_pose_in_tcp(scene, data, 0)
    nominal_position, nominal_quat = nominal_block_pose_in_tcp(scene, 0)
    nominal_position[1] += 0.008  # the nominal pose includes the squeeze against the pads
    np.testing.assert_allclose(position, nominal_position, atol=1e-4)
    assert abs(abs(float(np.dot(quat, nominal_quat))) - 1.0) < 1e-6


def test_other_blocks_are_obstacles_and_sync_copies_them(
    scene: Scene, checker: WorkCellChecker, solver: IKSolver
) -> None:
    q = above_table(solver, 0.10)
    data = mujoco.MjData(scene.model)
    scene.reset(data)
    adr = scene.block_qpos[1]
    data.qpos[adr : adr + 3] = [*OPEN_SPOT, TABLE_TOP + 0.02]
    mujoco.mj_forward(scene.model, data)
    low = above_table(solver, 0.05)
    assert checker(low)
    checker.sync(data)
    assert not checker(low)
    assert {c.second for c in checker.contacts(low)} == {"block_1"}
    assert checker(q)
    checker.sync()
    assert checker(low)


def test_finger_opening_is_checked(
    scene: Scene, checker: WorkCellChecker, solver: IKSolver
) -> None:
    """A block 7.5 cm beside the TCP, on the side the movable finger opens to (world -y for a
    gripper pointing down): the closed gripper clears it, the open finger (8–10 cm out) hits it."""
    q = above_table(solver, 0.03)
    tcp = scene.robot.tcp_pose(q)[0]
    polygon = scene.patch.blocks[scene.patch.targets[1]].polygon
    data = mujoco.MjData(scene.model)
    scene.reset(data)
    adr = scene.block_qpos[1]
    data.qpos[adr : adr + 3] = [tcp[0], tcp[1] - 0.075 - polygon[:, 1].max(), TABLE_TOP + 0.02]
    data.qpos[adr + 3 : adr + 7] = [1.0, 0.0, 0.0, 0.0]
    checker.sync(data)
    assert checker(q)
    checker.set_finger_opening(0.13)
    assert {(c.first, c.second) for c in checker.contacts(q)} == {
        ("robot/gripper/movable_finger", "block_1"),
        ("robot/gripper/movable_pad", "block_1"),
    }
    with pytest.raises(FingerOpeningError, match="outside the finger's range"):
        checker.set_finger_opening(0.2)


def test_checker_follows_the_scene_layout_and_leaves_its_model_alone() -> None:
    """Moving the assembly site moves the fixed cells the checker tests against."""
    scene = build_scene(robot="iiwa14", n_blocks=1, block_seed=0)
    checker = WorkCellChecker(scene)
    solver = IKSolver(scene.robot.model, scene.robot.tcp_frame, rest=HOME_Q)
    slot, _ = scene.target_pose(0)
    q = solver.solve_pose(np.array([slot[0], slot[1], TABLE_TOP + 0.03]), DOWN, HOME_Q).q
    assert not checker(q)
    assert any(c.second.startswith("cell_") for c in checker.contacts(q))
    feeder_block_before = scene.feeder_pose(0)[0]
    scene.move_layout(
        scene.feeder_xy + np.array([0.0, -0.1]), scene.assembly_xy + np.array([0.3, 0.0])
    )
    assert checker(q), checker.contacts(q)
    assert scene.feeder_pose(0)[0][1] == pytest.approx(feeder_block_before[1] - 0.1)
    adr = scene.block_qpos[0]
    np.testing.assert_allclose(checker.data.qpos[adr : adr + 3], scene.feeder_pose(0)[0])
    checker(q, margin=0.02)
    assert np.all(scene.model.geom_margin == 0.0)
    assert scene.model.geom_conaffinity[scene.model.geom("table").id] == 1


def test_check_path_of_a_free_path(checker: WorkCellChecker) -> None:
    target = HOME_Q + np.array([0.5, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0])
    result = checker.check_path(np.array([HOME_Q, target]), max_step=0.01)
    assert result.collision_free and result.waypoint is None and result.q is None
    assert result.samples == 51 and result.contacts == ()
    assert result.reason == "collision free (51 configurations checked)"
    assert checker.check_path(HOME_Q[None, :]).samples == 1
    into = checker.check_path(np.array([HOME_Q, HOME_Q, INTO_TABLE]))
    assert not into.collision_free and into.waypoint == 1
    assert into.q[1] > HOME_Q[1]


def test_sample_free_configurations(scene: Scene, checker: WorkCellChecker) -> None:
    first = sample_free_configurations(checker, 5, np.random.default_rng(3), margin=0.02)
    again = sample_free_configurations(checker, 5, np.random.default_rng(3), margin=0.02)
    np.testing.assert_array_equal(first, again)
    assert first.shape == (5, 7)
    for q in first:
        assert checker(q, margin=0.02) and scene.robot.limits.contains(q)
        x, y, z = scene.robot.tcp_pose(q)[0]
        assert TABLE_X[0] < x < TABLE_X[1] and TABLE_Y[0] < y < TABLE_Y[1]
        assert z >= TABLE_TOP + 0.05
    with pytest.raises(
        CollisionCheckError, match=r"found [01] of 5 valid configurations .* in 1 draws"
    ):
        sample_free_configurations(checker, 5, np.random.default_rng(0), max_draws=1)


def test_bad_input_raises_precise_errors(scene: Scene, checker: WorkCellChecker) -> None:
    with pytest.raises(UnknownBlockError, match="expected an integer from 0 to 1") as caught:
        checker.hold(2)
    assert isinstance(caught.value, HybridEnvError) and isinstance(caught.value, ValueError)
    with pytest.raises(UnknownBlockError):
        WorkCellChecker(scene, held_block=True)
    with pytest.raises(PoseError, match="non-zero quaternion"):
        checker.hold(0, (np.zeros(3), np.zeros(4)))
    with pytest.raises(PoseError):
        checker.hold(0, (np.array([0.0, np.nan, 0.0]), DOWN))
    assert checker.held_block is None
    with pytest.raises(JointInputError, match="7 finite joint positions"):
        checker.contacts(np.zeros(6))
    with pytest.raises(JointInputError, match="NaN"):
        checker.check_path(np.full((2, 7), np.nan))
    with pytest.raises(JointInputError, match=r"expected \(N >= 1, 7\)"):
        checker.check_path(np.zeros((0, 7)))
    with pytest.raises(MarginError, match="expected a finite value >= 0"):
        checker.contacts(HOME_Q, margin=-0.01)
    with pytest.raises(MarginError, match="max_step"):
        checker.check_path(HOME_Q[None, :], max_step=0.0)


def test_a_checker_built_holding_a_block(scene: Scene) -> None:
    holding = WorkCellChecker(scene, held_block=1)
    assert holding.held_block == 1
    assert holding(HOME_Q, margin=0.02)
