"""Tests of the reference guard (hybrid_env.control.guard): the lead, wrench, rotation and
workspace clamps with their numbers, the limiting time, and the skills that fail on it: a DMP
and a straight move toward a goal 10 cm below the table top press with a bounded force and fail
after the guard's hold time, naming the constraint."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from hybrid_env.control.errors import GainError, TargetError
from hybrid_env.control.guard import (
    HOLD_TIME,
    MAX_FORCE,
    MAX_REFERENCE_LEAD,
    WORKSPACE_LOW,
    GuardLimits,
    ReferenceGuard,
    _rotation_vector,
)
from hybrid_env.envs.arguments import EnvSpecError
from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
from hybrid_env.fine import run_dmp, tcp_pose
from hybrid_env.options.library import OptionLibrary, default_library_path
from hybrid_env.options.move import MoveOption
from hybrid_env.options.robot import SimulatedRobot
from hybrid_env.resources import config_path
from hybrid_env.scene import TABLE_TOP
from skills import spatial
from skills.dmp import CartesianDMP
from skills.options import OptionStatus

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
K = np.array([800.0, 800.0, 800.0, 60.0, 60.0, 60.0])
TCP = np.array([0.5, 0.0, 1.0])
PRESS_STIFFNESS = 2000.0
"""Stiffness (N/m) of the pressing tests."""
PRESS_LIMITS = GuardLimits(
    max_lead=0.008, workspace_low=[-0.6, -0.9, TABLE_TOP + 0.005], hold_time=0.3
)
"""A floor 5 mm above the table, 10 mm below the fingertips' reach (the TCP is 15 mm above
them), so the 8 mm lead limit binds while the fingers press on the table."""


def test_a_reference_within_every_limit_passes_unchanged_with_its_twist() -> None:
    guard = ReferenceGuard()
    twist = np.arange(6.0)
    out = guard.apply(TCP + np.array([0.03, 0.0, 0.0]), IDENTITY, twist, TCP, IDENTITY, K, 0.0)
    np.testing.assert_array_equal(out.position, TCP + np.array([0.03, 0.0, 0.0]))
    assert out.twist is twist and not guard.limiting and guard.limited_for == 0.0
    np.testing.assert_allclose(guard.pressing_wrench, [24.0, 0, 0, 0, 0, 0], atol=1e-12)


def test_the_lead_is_clamped_to_its_limit_along_its_direction() -> None:
    guard = ReferenceGuard()
    lead = np.array([0.06, 0.0, -0.08])
    out = guard.apply(TCP + lead, IDENTITY, np.ones(6), TCP, IDENTITY, K, 0.0)
    np.testing.assert_allclose(out.position - TCP, lead * MAX_REFERENCE_LEAD / 0.1, atol=1e-12)
    assert out.twist is None
    (limit,) = guard.limitations
    assert (limit.constraint, limit.value, limit.limit) == ("lead", pytest.approx(0.1), 0.05)
    assert np.linalg.norm(guard.pressing_wrench[:3]) == pytest.approx(800.0 * 0.05)


def test_a_stiff_controller_gets_the_lead_that_makes_the_force_limit() -> None:
    guard = ReferenceGuard()
    stiff = np.array([5000.0, 5000.0, 5000.0, 60.0, 60.0, 60.0])
    out = guard.apply(TCP + np.array([0.0, 0.04, 0.0]), IDENTITY, None, TCP, IDENTITY, stiff, 0.0)
    assert out.position[1] - TCP[1] == pytest.approx(MAX_FORCE / 5000.0)
    (limit,) = guard.limitations
    assert (limit.constraint, limit.axis, limit.value) == ("wrench", 1, pytest.approx(200.0))
    assert guard.pressing_wrench[1] == pytest.approx(MAX_FORCE)


@pytest.mark.parametrize(
    ("angle", "k_rot", "kept", "constraint"),
    ((1.0, 60.0, 0.5, "rotation_lead"), (0.3, 200.0, 0.15, "torque")),
)
def test_the_rotation_lead_is_clamped_by_angle_and_by_torque(
    angle: float, k_rot: float, kept: float, constraint: str
) -> None:
    guard = ReferenceGuard()
    tcp_quat = spatial.from_rotation_vector([0.2, 0.0, 0.0])
    desired = spatial.multiply(spatial.about_z(angle), tcp_quat)
    stiffness = np.array([800.0, 800.0, 800.0, k_rot, k_rot, k_rot])
    out = guard.apply(TCP, desired, None, TCP, tcp_quat, stiffness, 0.0)
    turn = spatial.rotation_vector(spatial.multiply(out.quaternion, spatial.conjugate(tcp_quat)))
    np.testing.assert_allclose(turn, [0.0, 0.0, kept], atol=1e-12)
    assert guard.limitations[0].constraint == constraint


def test_the_workspace_keeps_the_reference_above_the_table_and_times_the_limiting() -> None:
    guard = ReferenceGuard()
    tcp = np.array([0.5, 0.0, TABLE_TOP + 0.03])
    below = np.array([0.5, 0.0, TABLE_TOP - 0.1])
    for step in range(501):
        out = guard.apply(below, IDENTITY, None, tcp, IDENTITY, K, step * 1e-3)
        assert out.position[2] == pytest.approx(TABLE_TOP)
        assert guard.exceeded == (step >= 500)
    assert guard.limited_for == pytest.approx(HOLD_TIME)
    assert guard.limitations[0].describe() == "workspace limit: z 0.650 m below 0.750 m"
    assert "0.50 s" in guard.reason and "workspace limit" in guard.reason
    guard.apply(tcp, IDENTITY, None, tcp, IDENTITY, K, 0.6)
    assert not guard.limiting and guard.limited_for == 0.0 and not guard.exceeded


def test_limits_are_validated() -> None:
    with pytest.raises(GainError, match=r"reference_guard: workspace_low .* must lie below"):
        IiwaBlockAssemblyEnv(reference_guard={"workspace_low": [0.0, 0.0, 3.0]})
    with pytest.raises(EnvSpecError, match="reference_guard: field 'max_lead' must be a number"):
        IiwaBlockAssemblyEnv(reference_guard={"max_lead": -1.0})
    assert GuardLimits().workspace_low == WORKSPACE_LOW


@pytest.fixture(scope="module")
def press_env() -> IiwaBlockAssemblyEnv:
    """The guard alone: the safety controller would stop the pressing arm (collision detection)
    before the guard's bound shows."""
    env = IiwaBlockAssemblyEnv(
        stiffness=(PRESS_STIFFNESS,) * 3 + (60.0,) * 3,
        reference_guard=PRESS_LIMITS,
        safety="off",
    )
    return env


def table_force(env: IiwaBlockAssemblyEnv) -> float:
    """Sum of the normal forces (N) of the robot's contacts with the table (simulator truth)."""
    model, data = env.model, env.data
    table = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "table")
    blocks = set(env.scene.block_bodies)
    force = np.zeros(6)
    total = 0.0
    for i in range(data.ncon):
        pair = (data.contact[i].geom1, data.contact[i].geom2)
        other = pair[1] if pair[0] == table else pair[0]
        if table in pair and model.geom_bodyid[other] not in blocks:
            mujoco.mj_contactForce(model, data, i, force)
            total += force[0]
    return total


def test_a_reference_driven_below_the_table_presses_with_the_lead_bound(
    press_env: IiwaBlockAssemblyEnv,
) -> None:
    env = press_env
    env.reset(seed=0)
    start, quat = tcp_pose(env)
    speed = 0.1
    twist = np.array([0.0, 0.0, -speed, 0.0, 0.0, 0.0])
    lowest = math.inf
    steps = 0
    while not env.guard.exceeded:
        desired = start - np.array([0.0, 0.0, speed * steps * 1e-3])
        reference = env.set_reference(desired, quat, twist)
        lowest = min(lowest, float(reference.position[2]))
        env.physics_step()
        steps += 1
    assert [limit.constraint for limit in env.guard.limitations] == ["workspace", "lead"]
    assert lowest >= TABLE_TOP + 0.005
    bound = PRESS_STIFFNESS * PRESS_LIMITS.max_lead
    assert table_force(env) == pytest.approx(bound, rel=0.1)
    assert np.linalg.norm(env.guard.pressing_wrench[:3]) == pytest.approx(bound, rel=1e-9)


def test_a_dmp_to_a_goal_below_the_table_fails_on_the_guard(
    press_env: IiwaBlockAssemblyEnv,
) -> None:
    env = press_env
    env.reset(seed=0)
    dmp = CartesianDMP.load(config_path("dmps", "iiwa14", "grasp.npz"))
    start, _ = tcp_pose(env)
    goal = np.array([start[0], start[1], TABLE_TOP - 0.10])
    lowest = math.inf
    limited = 0
    original = env.physics_step

    def step() -> None:
        nonlocal lowest, limited
        lowest = min(lowest, float(env.controller.target("position")[2]))
        original()
        limited += env.guard.limiting

    env.physics_step = step  # type: ignore[method-assign]
    outcome = run_dmp(env, dmp, goal, dmp.goal_quaternion, tau=1.5)
    assert not outcome.success and "lead limit" in outcome.reason
    assert f"back for {PRESS_LIMITS.hold_time:.2f} s" in outcome.reason
    assert lowest >= TABLE_TOP + 0.005
    assert limited == round(PRESS_LIMITS.hold_time / 1e-3) + 1


def test_a_move_below_the_table_fails_on_the_workspace_limit(
    press_env: IiwaBlockAssemblyEnv,
) -> None:
    env = press_env
    env.reset(seed=1)
    robot = SimulatedRobot(env, OptionLibrary.load(default_library_path("iiwa14")))
    try:
        start, _ = tcp_pose(env)
        goal = np.array([start[0], start[1], TABLE_TOP - 0.10])
        move = MoveOption(robot, "approach(test)", lambda: (goal, None))
        result = move.start()
        while not result.done:
            result = move.step()
        assert result.status is OptionStatus.FAILURE
        assert "the reference guard held the reference back for 0.30 s" in result.reason
    finally:
        robot.close()


def test_the_rotation_lead_on_floats_is_spatial_rotation_vector_to_the_bit() -> None:
    """The guard's per-step rotation vector repeats the array function's operations."""
    rng = np.random.default_rng(7)
    quaternions = spatial.normalise(rng.normal(size=(20_000, 4)))
    quaternions[:50, 1:] *= 1e-13  # the small-angle branch
    floats = np.array([_rotation_vector(tuple(q.tolist())) for q in quaternions])
    np.testing.assert_array_equal(floats, spatial.rotation_vector(quaternions))


@pytest.mark.parametrize(
    ("position", "quaternion", "message"),
    (
        (np.array([0.5, np.nan, 1.0]), IDENTITY, r"reference position must be 3 finite numbers"),
        (np.zeros(4), IDENTITY, r"reference position must be 3 finite numbers \(m\), got shape"),
        (TCP, np.array([1.0, 0.0, np.inf, 0.0]), r"reference quaternion must be 4 finite"),
        (TCP, [1.0, 0.0, 0.0], r"reference quaternion must be 4 finite numbers"),
    ),
)
def test_a_bad_desired_reference_is_refused_before_the_guard_changes(
    position: np.ndarray, quaternion: np.ndarray, message: str
) -> None:
    guard = ReferenceGuard()
    guard.apply(TCP + np.array([0.0, 0.0, -0.3]), IDENTITY, None, TCP, IDENTITY, K, 0.0)
    before = (guard.limitations, guard.limited_for, guard.pressing_wrench.tolist())
    with pytest.raises(TargetError, match=message):
        guard.apply(position, quaternion, None, TCP, IDENTITY, K, 0.001)
    assert (guard.limitations, guard.limited_for, guard.pressing_wrench.tolist()) == before
