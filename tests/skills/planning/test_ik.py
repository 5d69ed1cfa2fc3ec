"""Damped least-squares IK of the iiwa 14's TCP: full pose, position only, unreachable targets."""

from __future__ import annotations

import numpy as np
import pytest

from hybrid_env.robot import Robot
from skills import spatial
from skills.planning import IKError, IKSettings, IKSolver, JointVectorError, SettingsError

REST = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0])


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot("iiwa14", base_position=(0.0, 0.0, 0.7))


@pytest.fixture
def solver(robot: Robot) -> IKSolver:
    return IKSolver(robot.model, robot.tcp_frame, rest=REST)


def test_full_pose_from_random_reachable_targets(robot: Robot, solver: IKSolver) -> None:
    rng = np.random.default_rng(3)
    limits = robot.limits
    for _ in range(20):
        position, quaternion = robot.tcp_pose(rng.uniform(limits.lower, limits.upper))
        result = solver.solve_pose(position, quaternion, REST)
        assert result.success, result.reason
        reached_position, reached_quaternion = robot.tcp_pose(result.q)
        assert np.linalg.norm(reached_position - position) < 1e-4
        assert spatial.angle_between(reached_quaternion, quaternion) < 1e-3
        assert result.position_error < 1e-4 and result.orientation_error < 1e-3
        assert np.all(result.q >= limits.lower) and np.all(result.q <= limits.upper)
        np.testing.assert_allclose(result.position, reached_position, atol=1e-12)
        assert spatial.angle_between(result.quaternion, reached_quaternion) < 1e-9
        assert result.iterations >= 1 and "converged" in result.reason


def test_position_only_keeps_orientation_free(robot: Robot, solver: IKSolver) -> None:
    seed_position, seed_quaternion = robot.tcp_pose(REST)
    for offset in ([0.05, -0.1, 0.08], [-0.12, 0.15, -0.1], [0.1, 0.1, 0.0]):
        target = seed_position + np.array(offset)
        result = solver.solve_position(target, REST)
        assert result.success, result.reason
        reached_position, reached_quaternion = robot.tcp_pose(result.q)
        assert np.linalg.norm(reached_position - target) < 1e-3
        assert result.orientation_error is None
        assert spatial.angle_between(result.quaternion, reached_quaternion) < 1e-9
        assert spatial.angle_between(reached_quaternion, seed_quaternion) < 0.6


def test_unreachable_target_fails_with_a_reason(robot: Robot, solver: IKSolver) -> None:
    far = np.array([2.0, 0.0, 0.7])
    pose = solver.solve_pose(far, np.array([1.0, 0.0, 0.0, 0.0]), REST)
    assert not pose.success
    assert pose.position_error > 0.5
    assert "did not converge in 5 attempt(s)" in pose.reason and "out of reach" in pose.reason
    position = solver.solve_position(far, REST)
    assert not position.success and position.position_error > 0.5
    assert "did not converge in 1 attempt(s)" in position.reason
    assert np.all(position.q >= robot.limits.lower) and np.all(position.q <= robot.limits.upper)


def test_quaternion_is_normalised_and_seed_clamped(robot: Robot, solver: IKSolver) -> None:
    position, quaternion = robot.tcp_pose(np.array([0.3, 0.6, -0.2, -1.1, 0.4, 0.9, 0.1]))
    seed = REST.copy()
    seed[3] = -5.0
    result = solver.solve_pose(position, 3.0 * quaternion, seed)
    assert result.success, result.reason
    assert result.orientation_error < 1e-3


def test_invalid_input_raises(robot: Robot, solver: IKSolver) -> None:
    with pytest.raises(IKError, match="norm 0"):
        solver.solve_pose(np.zeros(3), np.zeros(4), REST)
    with pytest.raises(IKError, match="3 finite numbers"):
        solver.solve_position(np.array([0.1, np.nan, 0.5]), REST)
    with pytest.raises(JointVectorError, match=r"seed has shape \(6,\)"):
        solver.solve_position(np.zeros(3), REST[:6])
    with pytest.raises(IKError, match="frame id"):
        IKSolver(robot.model, robot.model.nframes + 3)
    with pytest.raises(SettingsError, match="max_step"):
        IKSettings(max_step=0.0)
