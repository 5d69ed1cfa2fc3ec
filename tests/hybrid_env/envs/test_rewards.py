"""Success of a placement, the metric every benchmark reports, against its stated tolerances.

A block is placed when it is within 5 mm and 5° of its target pose, at rest and released (not
touching the gripper) — hybrid_env/envs/rewards.py and the env's docstrings. The tolerances are
written here as literals, not read from the module, so that a changed tolerance fails. The
function-level tests build goal arrays directly; the env-level ones put the block at its target
by writing ``qpos`` and calling ``mj_forward`` (no simulation). Units: metres, radians;
quaternions w-x-y-z.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import mujoco
import numpy as np
import pytest
from simtools import rotation_of, solve_ik

from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
from hybrid_env.envs.rewards import compute_reward, is_success, pose_errors
from hybrid_env.grasping import grasp_tcp_in_block
from hybrid_env.options import OptionLibrary, SimulatedRobot, default_library_path
from hybrid_env.scene import HOME_Q
from skills import spatial

TOLERANCE_M = 0.005
"""Stated position tolerance of success (m)."""

TOLERANCE_DEG = 5.0
"""Stated orientation tolerance of success (degrees)."""

INSIDE, OUTSIDE = 0.98, 1.02
"""Fractions of a tolerance just inside (4.9 mm, 4.9°) and just outside (5.1 mm, 5.1°)."""

AT_REST = {"block_at_rest": True, "released": True}

TARGET = np.array([0.45, 0.3, 0.79, *spatial.from_rotation_vector([0.0, 0.0, 0.7])])
"""A desired goal: position (m, world) and a quaternion yawed by 0.7 rad."""

DIRECTIONS = [
    np.array(v, dtype=float) / np.linalg.norm(v)
    for v in ([1, 0, 0], [0, -1, 0], [0, 0, 1], [1, 1, -1])
]
"""Unit directions (world) of the position offsets."""

AXES = [np.array(v, dtype=float) / np.linalg.norm(v) for v in ([0, 0, 1], [1, 0, 0], [1, -2, 1])]
"""Unit rotation axes (world) of the orientation offsets."""


def offset(
    goal: np.ndarray, shift: np.ndarray | None = None, rotation: np.ndarray | None = None
) -> np.ndarray:
    """``goal`` moved by ``shift`` (m, world) and rotated by the rotation vector ``rotation``."""
    position = goal[:3] + (np.zeros(3) if shift is None else shift)
    turn = spatial.from_rotation_vector(np.zeros(3) if rotation is None else rotation)
    return np.concatenate([position, spatial.multiply(turn, goal[3:])])


# ---------------------------------------------------------------------------- is_success


@pytest.mark.parametrize("direction", DIRECTIONS)
def test_position_error_inside_5_mm_succeeds_and_outside_fails(direction: np.ndarray) -> None:
    inside = offset(TARGET, shift=INSIDE * TOLERANCE_M * direction)
    outside = offset(TARGET, shift=OUTSIDE * TOLERANCE_M * direction)
    position, orientation = pose_errors(inside, TARGET)
    assert position == pytest.approx(0.0049, abs=1e-12)
    assert orientation == pytest.approx(0.0, abs=1e-7)
    assert is_success(inside, TARGET, AT_REST)
    assert pose_errors(outside, TARGET)[0] == pytest.approx(0.0051, abs=1e-12)
    assert not is_success(outside, TARGET, AT_REST)


@pytest.mark.parametrize("axis", AXES)
def test_orientation_error_inside_5_degrees_succeeds_and_outside_fails(axis: np.ndarray) -> None:
    inside = offset(TARGET, rotation=math.radians(INSIDE * TOLERANCE_DEG) * axis)
    outside = offset(TARGET, rotation=math.radians(OUTSIDE * TOLERANCE_DEG) * axis)
    position, orientation = pose_errors(inside, TARGET)
    assert position == 0.0
    assert math.degrees(orientation) == pytest.approx(4.9, abs=1e-6)
    assert is_success(inside, TARGET, AT_REST)
    assert math.degrees(pose_errors(outside, TARGET)[1]) == pytest.approx(5.1, abs=1e-6)
    assert not is_success(outside, TARGET, AT_REST)


def test_both_errors_just_inside_succeed_and_one_outside_fails() -> None:
    shift = INSIDE * TOLERANCE_M * DIRECTIONS[3]
    rotation = math.radians(INSIDE * TOLERANCE_DEG) * AXES[2]
    assert is_success(offset(TARGET, shift, rotation), TARGET, AT_REST)
    assert not is_success(offset(TARGET, OUTSIDE / INSIDE * shift, rotation), TARGET, AT_REST)
    assert not is_success(offset(TARGET, shift, OUTSIDE / INSIDE * rotation), TARGET, AT_REST)


def test_quaternion_sign_does_not_matter() -> None:
    flipped = TARGET.copy()
    flipped[3:] *= -1.0
    assert is_success(flipped, TARGET, AT_REST)


@pytest.mark.parametrize(
    "facts",
    [
        {"block_at_rest": True, "released": False},
        {"block_at_rest": False, "released": True},
        {"block_at_rest": False, "released": False},
    ],
)
def test_a_held_or_moving_block_at_its_target_is_not_a_success(facts: dict[str, bool]) -> None:
    assert not is_success(TARGET, TARGET, facts)
    assert compute_reward(TARGET, TARGET, facts, "sparse") == -1.0
    assert compute_reward(TARGET, TARGET, AT_REST, "sparse") == 0.0


def test_one_goal_pair_gives_the_batched_errors_to_the_bit() -> None:
    """The env's per-step path (one pair of goals, on floats) and the vectorised one (HER
    relabelling) compute the same numbers."""
    rng = np.random.default_rng(4)
    achieved, desired = rng.normal(size=(2, 500, 7))
    for goals in (achieved, desired):
        goals[:, 3:] /= np.linalg.norm(goals[:, 3:], axis=1, keepdims=True)
    batched = pose_errors(achieved, desired)
    for i in range(len(achieved)):
        one = pose_errors(achieved[i], desired[i])
        assert one[0] == batched[0][i] and one[1] == batched[1][i]


def test_batched_success_takes_the_facts_of_each_transition() -> None:
    """The HER relabelling path: (n, 7) goals with one info dict per transition."""
    achieved = np.stack([TARGET] * 4)
    infos = [
        AT_REST,
        {"block_at_rest": True, "released": False},
        {"block_at_rest": False, "released": True},
        AT_REST,
    ]
    achieved[3] = offset(TARGET, shift=OUTSIDE * TOLERANCE_M * DIRECTIONS[0])
    np.testing.assert_array_equal(
        is_success(achieved, np.stack([TARGET] * 4), infos), [True, False, False, False]
    )
    np.testing.assert_array_equal(
        compute_reward(achieved, np.stack([TARGET] * 4), infos, "sparse"), [0.0, -1.0, -1.0, -1.0]
    )


# ---------------------------------------------------------------------------- in the env


@pytest.fixture(scope="module")
def env() -> Iterator[IiwaBlockAssemblyEnv]:
    environment = IiwaBlockAssemblyEnv()
    yield environment
    environment.close()


@pytest.fixture(scope="module")
def robot(env: IiwaBlockAssemblyEnv) -> Iterator[SimulatedRobot]:
    """The options layer's view of the same env (``block_in_slot``, the options env's test)."""
    simulated = SimulatedRobot(env, OptionLibrary.load(default_library_path("iiwa14")))
    yield simulated
    simulated.close()


def place_block(
    env: IiwaBlockAssemblyEnv,
    shift: np.ndarray | None = None,
    rotation: np.ndarray | None = None,
    velocity: np.ndarray | None = None,
    held: bool = False,
) -> None:
    """Put block 0 at its target pose moved by ``shift`` (m) and turned by ``rotation`` (rad,
    world rotation vector), with free-joint velocity ``velocity`` (6: m/s, rad/s); the arm at
    home, or (``held``) with the closed gripper at the block's grasp. No physics step."""
    env.reset(seed=0)
    scene, data = env.scene, env.data
    position, quat = scene.target_pose(0)
    pose = offset(np.concatenate([position, quat]), shift, rotation)
    adr = scene.block_qpos[0]
    data.qpos[adr : adr + 7] = pose
    dof = env.model.jnt_dofadr[env.model.body_jntadr[scene.block_bodies[0]]]
    data.qvel[dof : dof + 6] = np.zeros(6) if velocity is None else velocity
    if held:
        tcp_position, tcp_quat = spatial.pose_multiply(
            (pose[:3], pose[3:]), grasp_tcp_in_block(scene, 0)
        )
        data.qpos[scene.arm_qpos] = solve_ik(scene, tcp_position, rotation_of(tcp_quat), HOME_Q)
    mujoco.mj_forward(env.model, data)
    np.testing.assert_allclose(data.xpos[scene.block_bodies[0]], pose[:3], atol=1e-12)


def env_success(env: IiwaBlockAssemblyEnv, robot: SimulatedRobot) -> tuple[bool, bool, bool]:
    """Success as the benchmarks read it: ``block_placed`` (strategy runs), ``is_success`` of the
    step info (RL training and evaluation) and the options layer's ``block_in_slot`` and rest."""
    info = env.step_info(env.observation())
    in_slot = robot.block_in_slot() and info["block_at_rest"]
    return env.block_placed(0), info["is_success"], in_slot


@pytest.mark.parametrize("direction", DIRECTIONS)
def test_env_success_at_4_9_mm_and_failure_at_5_1_mm(
    env: IiwaBlockAssemblyEnv, robot: SimulatedRobot, direction: np.ndarray
) -> None:
    place_block(env, shift=INSIDE * TOLERANCE_M * direction)
    assert env_success(env, robot) == (True, True, True)
    assert env.step_info(env.observation())["position_error"] == pytest.approx(0.0049, abs=1e-9)
    place_block(env, shift=OUTSIDE * TOLERANCE_M * direction)
    assert env_success(env, robot) == (False, False, False)


@pytest.mark.parametrize("axis", AXES)
def test_env_success_at_4_9_degrees_and_failure_at_5_1_degrees(
    env: IiwaBlockAssemblyEnv, robot: SimulatedRobot, axis: np.ndarray
) -> None:
    place_block(env, rotation=math.radians(INSIDE * TOLERANCE_DEG) * axis)
    assert env_success(env, robot) == (True, True, True)
    error = env.step_info(env.observation())["orientation_error"]
    assert math.degrees(error) == pytest.approx(4.9, abs=1e-6)
    place_block(env, rotation=math.radians(OUTSIDE * TOLERANCE_DEG) * axis)
    assert env_success(env, robot) == (False, False, False)


def test_env_block_held_by_the_gripper_at_its_target_is_not_placed(
    env: IiwaBlockAssemblyEnv, robot: SimulatedRobot
) -> None:
    place_block(env, held=True)
    info = env.step_info(env.observation())
    assert env.touching_gripper(0)
    assert info["released"] is False
    assert info["position_error"] == 0.0 and info["block_at_rest"] is True
    assert env_success(env, robot) == (False, False, False)
    assert env.step_info(env.observation())["blocks_placed"] == 0


@pytest.mark.parametrize(
    "velocity",
    [np.array([0.02, 0.0, 0.0, 0.0, 0.0, 0.0]), np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.5])],
    ids=["sliding 2 cm/s", "spinning 0.5 rad/s"],
)
def test_env_block_moving_at_its_target_is_not_placed(
    env: IiwaBlockAssemblyEnv, robot: SimulatedRobot, velocity: np.ndarray
) -> None:
    place_block(env, velocity=velocity)
    info = env.step_info(env.observation())
    assert info["position_error"] == 0.0 and info["released"] is True
    assert info["block_at_rest"] is False
    assert env_success(env, robot) == (False, False, False)


def test_env_block_at_rest_and_released_at_its_target_is_placed(
    env: IiwaBlockAssemblyEnv, robot: SimulatedRobot
) -> None:
    place_block(env)
    info = env.step_info(env.observation())
    assert (info["released"], info["block_at_rest"]) == (True, True)
    assert env_success(env, robot) == (True, True, True)
    assert info["blocks_placed"] == 1
    assert info["reward_success"] == 0.0  # sparse: 0 on success
