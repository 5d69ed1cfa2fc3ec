"""Joint-space planning on a MuJoCo work cell, time parameterisation and the dense re-check.

The validity checker is built here from a MuJoCo model (the skills library itself never imports
mujoco): the iiwa 14 stands at (0, 0, 0.7) on a table, with a tall box in front of it.
"""

from __future__ import annotations

import itertools
import time
import warnings
from collections.abc import Iterator, Sequence

import mujoco
import numpy as np
import pytest

from hybrid_env.robot import ARM_JOINTS, Robot
from skills.planning import (
    PLANNER_NAMES,
    CheckerProtocolError,
    JointSpacePlanner,
    JointVectorError,
    PlannerSettings,
    PlanningError,
    PlanStatus,
    SettingsError,
    TimingSettings,
    UnknownPlannerError,
    densify,
    planner_name,
    seed_ompl,
    time_parameterise,
)

BASE = (0.0, 0.0, 0.7)
TABLE = ("table", (0.4, 0.0, 0.35), (0.8, 0.8, 0.35))
PILLAR = ("pillar", (0.55, 0.0, 1.1), (0.06, 0.06, 0.4))
GOAL = np.array([1.0, 1.0, 0.0, -1.0, 0.0, 1.0, 0.0])
IN_PILLAR = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0])
MARGIN = 0.02
DENSE_STEP = 0.005
DT = 0.001
VELOCITY_SCALE = 0.5
ACCELERATION = 2.0


class MujocoChecker:
    """Collision checker of the robot in a world of boxes; clearance ``margin`` (m) applies to
    robot-environment pairs, self-collision pairs must merely not penetrate."""

    def __init__(self, robot: Robot, boxes: Sequence[tuple[str, tuple, tuple]]) -> None:
        world = mujoco.MjSpec()
        world.option.timestep = 0.001
        world.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        for name, pos, size in boxes:
            world.worldbody.add_geom(
                name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(pos), size=list(size)
            )
        frame = world.worldbody.add_frame(pos=list(BASE))
        frame.attach_body(robot.spec().body("link0"), "", "")
        world.add_exclude(bodyname1="link0", bodyname2="link1")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self.model = world.compile()
        self.data = mujoco.MjData(self.model)
        self.qpos_address = np.array([self.model.joint(n).qposadr[0] for n in ARM_JOINTS])
        self.robot_geom = self.model.geom_bodyid >= self.model.body("link0").id
        self.margin = 0.0

    def __call__(self, q: np.ndarray, *, margin: float = 0.0) -> bool:
        model, data = self.model, self.data
        if margin != self.margin:
            model.geom_margin[self.robot_geom] = margin
            self.margin = margin
        data.qpos[self.qpos_address] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        count = data.ncon
        if count == 0:
            return True
        distance = data.contact.dist[:count]
        geoms = data.contact.geom[:count]
        internal = self.robot_geom[geoms[:, 0]] & self.robot_geom[geoms[:, 1]]
        return not bool(np.any(np.where(internal, distance < 0.0, distance < margin)))


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot("iiwa14", base_position=BASE)


@pytest.fixture(scope="module")
def checker(robot: Robot) -> MujocoChecker:
    return MujocoChecker(robot, [TABLE, PILLAR])


@pytest.fixture(scope="module")
def planner(robot: Robot, checker: MujocoChecker) -> Iterator[JointSpacePlanner]:
    seed_ompl(5)
    settings = PlannerSettings(
        planning_margin=MARGIN,
        time_limit=2.0,
        timing=TimingSettings(velocity_scale=VELOCITY_SCALE, acceleration_limit=ACCELERATION),
    )
    with JointSpacePlanner(
        robot.limits.lower, robot.limits.upper, robot.limits.velocity, checker, settings
    ) as owned:
        yield owned


def random_free_configurations(
    robot: Robot, checker: MujocoChecker, count: int, seed: int
) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    found: list[np.ndarray] = []
    while len(found) < count:
        q = rng.uniform(robot.limits.lower, robot.limits.upper)
        if checker(q, margin=MARGIN):
            found.append(q)
    return found


def first_collision(checker: MujocoChecker, path: np.ndarray) -> int | None:
    """Independent dense re-check: straight segments split to at most DENSE_STEP per joint."""
    for a, b in itertools.pairwise(path):
        count = int(np.ceil(np.max(np.abs(b - a)) / DENSE_STEP)) + 1
        for index, q in enumerate(np.linspace(a, b, count)):
            if not checker(q):
                return index
    return None


def test_scene_has_the_expected_obstacles(checker: MujocoChecker) -> None:
    assert checker(GOAL, margin=MARGIN)
    assert not checker(IN_PILLAR)
    assert checker(np.zeros(7), margin=MARGIN)


def test_random_starts_reach_the_goal(
    robot: Robot, checker: MujocoChecker, planner: JointSpacePlanner
) -> None:
    velocity_limit = VELOCITY_SCALE * robot.limits.velocity
    for start in random_free_configurations(robot, checker, count=4, seed=11):
        result = planner.plan(start, GOAL)
        assert result.status is PlanStatus.SUCCESS, result.reason
        assert result.success and result.planner == "RRTConnect"
        assert result.reason == "path found"
        assert result.planning_margin == MARGIN
        assert np.max(np.abs(result.path[0] - start)) < 1e-9
        assert np.max(np.abs(result.path[-1] - GOAL)) < 1e-9
        assert np.max(np.abs(np.diff(result.path, axis=0))) <= 0.05 + 1e-12
        assert first_collision(checker, result.path) is None
        times, q, qd = result.trajectory.sample_uniform(DT)
        assert times[-1] >= result.trajectory.duration > 0.0
        assert np.max(np.abs(q[-1] - GOAL)) < 1e-9 and np.max(np.abs(qd[-1])) == 0.0
        assert np.max(np.abs(q[0] - start)) < 1e-9
        assert all(checker(sample) for sample in q)
        finite_difference = np.diff(q, axis=0) / DT
        assert np.max(np.abs(finite_difference) / velocity_limit) <= 1.001
        assert np.max(np.abs(qd) / velocity_limit) <= 1.001
        assert np.max(np.abs(np.diff(qd, axis=0) / DT)) <= ACCELERATION * 1.01
        timings = result.timings
        stages = timings.planning + timings.simplification + timings.time_parameterisation
        assert 0.0 < timings.planning <= 2.0 and timings.time_parameterisation > 0.0
        assert stages + timings.dense_check <= timings.total


@pytest.mark.parametrize("name", PLANNER_NAMES)
def test_every_planner_finds_a_checked_path(
    robot: Robot, checker: MujocoChecker, planner: JointSpacePlanner, name: str
) -> None:
    start = np.array([-1.0, 1.0, 0.0, -1.0, 0.0, 1.0, 0.0])
    settings = PlannerSettings(planner=name, planning_margin=MARGIN, time_limit=2.0)
    result = planner.plan(start, GOAL, settings)
    assert result.status is PlanStatus.SUCCESS, result.reason
    assert result.planner == name
    assert np.max(np.abs(result.path[-1] - GOAL)) < 1e-9
    assert first_collision(checker, result.path) is None


def test_goal_in_collision_is_reported_at_once(planner: JointSpacePlanner) -> None:
    result = planner.plan(np.zeros(7), IN_PILLAR)
    assert result.status is PlanStatus.GOAL_IN_COLLISION
    assert "goal in collision" in result.reason
    assert result.path.shape == (0, 7) and result.trajectory is None
    assert result.timings.total < 0.1


def test_start_in_collision_is_reported(planner: JointSpacePlanner) -> None:
    result = planner.plan(IN_PILLAR, GOAL)
    assert result.status is PlanStatus.START_IN_COLLISION
    assert "start in collision" in result.reason


def test_goal_and_start_outside_limits(robot: Robot, planner: JointSpacePlanner) -> None:
    outside = GOAL.copy()
    outside[3] = robot.limits.lower[3] - 0.01
    result = planner.plan(np.zeros(7), outside)
    assert result.status is PlanStatus.GOAL_OUTSIDE_LIMITS
    assert "goal outside joint limits (joint index 3)" in result.reason
    result = planner.plan(outside, GOAL)
    assert result.status is PlanStatus.START_OUTSIDE_LIMITS
    assert not result.success and result.trajectory is None


def test_enclosed_goal_gives_no_path_within_the_time_out(
    robot: Robot, checker: MujocoChecker
) -> None:
    """The goal sits inside a joint-space shell 0.1 < |q - goal|_inf < 0.2 rad: unreachable."""

    def enclosed(q: np.ndarray, *, margin: float = 0.0) -> bool:
        distance = float(np.max(np.abs(q - GOAL)))
        return not 0.1 < distance < 0.2 and checker(q, margin=margin)

    time_limit = 0.5
    settings = PlannerSettings(planning_margin=MARGIN, time_limit=time_limit)
    limits = robot.limits
    with JointSpacePlanner(limits.lower, limits.upper, limits.velocity, enclosed) as shelled:
        began = time.perf_counter()
        result = shelled.plan(np.zeros(7), GOAL, settings)
        elapsed = time.perf_counter() - began
    assert result.status is PlanStatus.NO_PATH
    assert "no path within the time-out of 0.5 s" in result.reason
    assert 0.9 * time_limit <= result.timings.planning <= time_limit + 0.3
    assert elapsed <= time_limit + 0.3


def test_goal_close_to_an_obstacle_is_planned_without_margin(
    checker: MujocoChecker, planner: JointSpacePlanner
) -> None:
    """Bisect toward the pillar for a goal with about 1 cm clearance: valid, but not at 2 cm."""
    free, blocked = 0.0, 1.0
    for _ in range(30):
        middle = 0.5 * (free + blocked)
        if checker(GOAL + middle * (IN_PILLAR - GOAL), margin=0.01):
            free = middle
        else:
            blocked = middle
    close = GOAL + free * (IN_PILLAR - GOAL)
    assert checker(close) and not checker(close, margin=MARGIN)
    result = planner.plan(np.zeros(7), close)
    assert result.status is PlanStatus.SUCCESS, result.reason
    assert result.planning_margin == 0.0
    assert "margin 0" in result.reason and "0.02 m" in result.reason
    assert np.max(np.abs(result.path[-1] - close)) < 1e-9
    assert first_collision(checker, result.path) is None


def test_dense_recheck_catches_an_obstacle_thinner_than_the_edge_resolution() -> None:
    """A 12 mrad slab across joint 0: OMPL's 1.5 rad edge checks step over it, 5 mrad can't."""
    lower, upper = -np.ones(3), np.ones(3)

    def slab(q: np.ndarray) -> bool:
        return abs(q[0] - 0.0137) > 0.006

    settings = PlannerSettings(edge_resolution=1.5, simplify_time=0.0, time_limit=1.0)
    with JointSpacePlanner(lower, upper, np.ones(3), slab, settings) as coarse:
        result = coarse.plan(np.array([-0.5, 0.0, 0.0]), np.array([0.5, 0.1, 0.0]))
    assert result.status is PlanStatus.DENSE_CHECK_FAILED
    assert "path fails the dense re-check (0.005 rad)" in result.reason
    assert result.trajectory is None and result.path.shape[0] >= 2


def test_start_equal_to_goal_gives_a_zero_length_trajectory(planner: JointSpacePlanner) -> None:
    result = planner.plan(GOAL, GOAL)
    assert result.status is PlanStatus.SUCCESS, result.reason
    assert result.trajectory.duration == 0.0
    q, qd = result.trajectory.sample(0.3)
    np.testing.assert_array_equal(q, GOAL)
    np.testing.assert_array_equal(qd, np.zeros(7))


def test_programming_errors_raise(robot: Robot, planner: JointSpacePlanner) -> None:
    with pytest.raises(JointVectorError, match=r"start has shape \(6,\), expected \(7,\)"):
        planner.plan(np.zeros(6), GOAL)
    with pytest.raises(JointVectorError, match="goal has a NaN"):
        planner.plan(np.zeros(7), np.full(7, np.nan))
    with pytest.raises(UnknownPlannerError, match="accepted values: RRTConnect, BITstar, PRMstar"):
        PlannerSettings(planner="RRT*")
    assert planner_name("bit*") == "BITstar" and planner_name("prmstar") == "PRMstar"

    def plain(q: np.ndarray) -> bool:
        return True

    limits = robot.limits
    with pytest.raises(CheckerProtocolError, match="no 'margin' keyword"):
        JointSpacePlanner(
            limits.lower,
            limits.upper,
            limits.velocity,
            plain,
            PlannerSettings(planning_margin=0.01),
        )
    with pytest.raises(SettingsError, match="expected below the joint space's extent"):
        JointSpacePlanner(
            limits.lower, limits.upper, limits.velocity, plain, PlannerSettings(edge_resolution=20)
        )
    closed = JointSpacePlanner(limits.lower, limits.upper, limits.velocity, plain)
    closed.close()
    with pytest.raises(PlanningError, match="closed"):
        closed.plan(np.zeros(7), GOAL)


def test_time_parameterisation_respects_limits_and_ends() -> None:
    waypoints = np.array([[0.0, 0.0, 0.0], [1.0, 0.5, -0.3], [1.2, -0.6, 0.2], [0.2, 0.2, 0.2]])
    path = densify(waypoints, 0.05)
    np.testing.assert_array_equal(path[[0, -1]], waypoints[[0, -1]])
    velocity = np.array([1.5, 1.0, 2.0])
    timing = time_parameterise(path, velocity, TimingSettings(0.5, (2.0, 1.0, 3.0)))
    assert timing.success and timing.reason == ""
    trajectory = timing.trajectory
    times, q, qd = trajectory.sample_uniform(DT)
    assert np.allclose(np.diff(times), DT)
    np.testing.assert_array_equal(q[-1], waypoints[-1])
    np.testing.assert_array_equal(q[0], waypoints[0])
    assert np.max(np.abs(np.diff(q, axis=0) / DT) / (0.5 * velocity)) <= 1.001
    acceleration = np.abs(np.diff(qd, axis=0) / DT)
    assert np.all(np.max(acceleration, axis=0) <= np.array([2.0, 1.0, 3.0]) * 1.01)
    single_q, single_qd = trajectory.sample(trajectory.duration / 2)
    assert single_q.shape == (3,) and single_qd.shape == (3,)
    repeated = time_parameterise(np.repeat(path, 2, axis=0), velocity, TimingSettings(0.5, 1.0))
    assert repeated.success
    np.testing.assert_array_equal(repeated.trajectory.sample(1e3)[0], waypoints[-1])
    dense = trajectory.dense_positions(DENSE_STEP)
    assert np.max(np.abs(np.diff(dense, axis=0))) <= DENSE_STEP
    np.testing.assert_array_equal(dense[-1], waypoints[-1])


def test_time_parameterisation_rejects_bad_input() -> None:
    with pytest.raises(JointVectorError, match=r"expected \(N >= 1, 3\)"):
        time_parameterise(np.zeros((4, 2)), np.ones(3))
    with pytest.raises(PlanningError, match="velocity_limits must be positive"):
        time_parameterise(np.zeros((4, 3)), np.array([1.0, 0.0, 1.0]))
    with pytest.raises(PlanningError, match="velocity_scale"):
        TimingSettings(velocity_scale=1.5)
