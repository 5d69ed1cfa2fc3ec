"""Alternative three-point grasps and the flipped wrist for blocks whose designed grasp the
wrist cannot turn to: the patch seeds on which ``reach(grasp)`` or ``reach(assembly)`` took joint
7 out of its limits, or within ``JOINT7_MARGIN`` of them (benchmarks/grasp_reach.py, seeds
0-99)."""

from __future__ import annotations

import math
from collections.abc import Callable

import gymnasium as gym
import numpy as np
import pinocchio as pin
import pytest

import hybrid_env  # noqa: F401  (registers the env ids)
from hybrid_env.blocks import MAX_OFF_CENTRE, make_patch
from hybrid_env.errors import BlockSpecError
from hybrid_env.grasping import grasp_tcp_in_block
from hybrid_env.options import OptionLibrary, SimulatedRobot, default_library_path
from hybrid_env.options.configurations import (
    JOINT5_MARGIN,
    JOINT7_MARGIN,
    block_configuration,
    choose_grasp,
)
from hybrid_env.scene import build_scene
from hybrid_env.strategies import run_episode

FIXED = {"iiwa14": (5, 85), "iiwa7": (85,)}
"""Patch seeds whose designed grasp is out of joint 7's reach and an alternative is not."""
FLIPPED = (10, 15, 19, 79)
"""Patch seeds whose ``reach(assembly)`` flips the wrist to keep joint 7 inside its margin (on
10, 15 and 19 the place ran joint 7 into the safety controller's axis range monitoring before;
79 had no reachable grasp at all)."""
NO_GRASP = (16, math.radians(-10.0))
"""A patch seed and feeder yaw (rad) for which the block's one grasp is out of joint 7's reach
and the grasp configuration cannot flip the wrist (joint 5 stands near 0)."""


def _feeder_turned(turn: float) -> Callable[[str], float]:
    """The ``target_turn`` of a feeder turned by ``turn`` (rad)."""
    return lambda target: turn if target == "block" else 0.0


def test_blocks_keep_their_designed_grasp_first_and_list_the_alternatives() -> None:
    for seed in range(20):
        patch = make_patch(seed, n_blocks=3)
        for block in patch.blocks:
            designed = block.grasps[0]
            np.testing.assert_array_equal(designed.point, block.grasp_point)
            assert designed.yaw == block.grasp_yaw and designed.width == block.grasp_width
            for alternative in block.grasps[1:]:
                assert alternative.off_centre <= MAX_OFF_CENTRE
                assert alternative.width <= 0.12
                assert abs(math.remainder(alternative.yaw - designed.yaw, 2 * math.pi)) > 1e-6
            taken = block.with_grasp(len(block.grasps) - 1)
            assert taken.grasp_yaw == block.grasps[-1].yaw
            assert taken.grasps == block.grasps
    with pytest.raises(BlockSpecError, match=r"has grasps 0 to \d+, got 9"):
        block.with_grasp(9)


@pytest.mark.parametrize("robot", ["iiwa14", "iiwa7"])
def test_an_alternative_grasp_brings_joint_7_within_its_limits(robot: str) -> None:
    library = OptionLibrary.load(default_library_path(robot))
    reference_yaw = library.reference.spec.grasp_yaw
    limits = None
    for seed in FIXED[robot]:
        scene = build_scene(robot=robot, block_seed=seed)
        limits = scene.robot.limits
        failures = [
            block_configuration(library, reference_yaw, scene, 0, name)[1]
            for name in library.reference.configurations
        ]
        assert any("takes joint 7 out of its limits" in text for text in failures), seed
        index, reason = choose_grasp(library, reference_yaw, scene, 0)
        assert index is not None and index > 0, (seed, reason)
        scene.take_grasp(0, index)
        assert scene.grasp_index(0) == index
        for name in library.reference.configurations:
            q, why = block_configuration(library, reference_yaw, scene, 0, name)
            assert q is not None, (seed, name, why)
            assert limits.lower[6] <= q[6] <= limits.upper[6]
        # the grasp pose follows the grasp taken
        block = scene.patch.blocks[scene.patch.targets[0]]
        np.testing.assert_array_equal(grasp_tcp_in_block(scene, 0)[0], block.grasps[index].point)
    seed, turn = NO_GRASP
    scene = build_scene(robot=robot, block_seed=seed)
    index, reason = choose_grasp(library, reference_yaw, scene, 0, _feeder_turned(turn))
    assert index is None
    assert reason.startswith("none of block 0's 1 grasps is reachable: grasp 0: turning 'grasp'")
    assert reason.endswith("takes joint 7 out of its limits")


@pytest.mark.parametrize("robot", ["iiwa14", "iiwa7"])
def test_a_flipped_wrist_holds_the_flange_pose_with_joint_7_inside_its_margin(robot: str) -> None:
    """(q5 ± π, −q6, q7 ± π) is the same TCP pose to rounding, every joint inside its limits."""
    library = OptionLibrary.load(default_library_path(robot))
    reference_yaw = library.reference.spec.grasp_yaw
    stored = library.store.get("assembly")
    for seed in FLIPPED:
        scene = build_scene(robot=robot, block_seed=seed)
        index, reason = choose_grasp(library, reference_yaw, scene, 0)
        assert index is not None, (seed, reason)
        scene.take_grasp(0, index)
        q, why = block_configuration(library, reference_yaw, scene, 0, "assembly")
        assert q is not None, (seed, why)
        limits, model = scene.robot.limits, scene.robot.model
        assert abs(abs(q[4] - stored[4]) - math.pi) < 1e-12 and q[5] == -stored[5], seed
        assert limits.lower[4] + JOINT5_MARGIN <= q[4] <= limits.upper[4] - JOINT5_MARGIN
        assert limits.lower[6] + JOINT7_MARGIN <= q[6] <= limits.upper[6] - JOINT7_MARGIN
        unflipped = stored.copy()
        unflipped[6] = q[6] + math.pi * (1.0 if q[6] < stored[6] else -1.0)
        poses = []
        for joints in (q, unflipped):
            data = model.createData()
            pin.framesForwardKinematics(model, data, joints)
            poses.append(data.oMf[scene.robot.tcp_frame])
        np.testing.assert_allclose(poses[0].translation, poses[1].translation, atol=1e-12)
        np.testing.assert_allclose(poses[0].rotation, poses[1].rotation, atol=1e-12)


def test_the_hybrid_robot_takes_the_alternative_and_a_reset_restores_the_designed_grasp() -> None:
    env = gym.make("hybrid_env/IiwaBlockAssembly-v0", block_seed=5, perception="exact").unwrapped
    env.reset(seed=0)
    sim = SimulatedRobot(env, OptionLibrary.load(default_library_path("iiwa14")))
    try:
        reach = sim.option("reach(grasp)")
        assert reach.goal is not None
        assert env.scene.grasp_index(0) > 0
        env.reset(seed=1)
        assert env.scene.grasp_index(0) == 0
    finally:
        sim.close()
        env.close()
    seed, turn = NO_GRASP
    env = gym.make(
        "hybrid_env/IiwaBlockAssembly-v0",
        block_seed=seed,
        perception="exact",
        pick_yaw=(turn, turn),
    ).unwrapped
    env.reset(seed=0)
    sim = SimulatedRobot(env, OptionLibrary.load(default_library_path("iiwa14")))
    try:
        reach = sim.option("reach(grasp)")
        assert reach.goal is None
        assert reach.missing.startswith("none of block 0's 1 grasps is reachable")
    finally:
        sim.close()
        env.close()


@pytest.mark.slow
def test_the_hybrid_assembles_a_block_it_takes_with_an_alternative_grasp() -> None:
    """One of the fixed seeds end to end; `benchmarks.grasp_reach` measures all 100 patch
    seeds' reaches."""
    result = run_episode(
        "hybrid", robot="iiwa14", perception="exact", block_seed=FIXED["iiwa14"][0]
    )
    assert result.success, result.run.reason
