"""Alternative three-point grasps for blocks whose designed grasp the wrist cannot turn to:
the patch seeds on which ``reach(grasp)`` or ``reach(assembly)`` took joint 7 out of its
limits (iiwa 14: 5, 78, 79, 85; iiwa 7: 78, 79, 85, of seeds 0-99; benchmarks/grasp_reach.py)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import hybrid_env  # noqa: F401  (registers the env ids)
from hybrid_env.blocks import MAX_OFF_CENTRE, make_patch
from hybrid_env.errors import BlockSpecError
from hybrid_env.grasping import grasp_tcp_in_block
from hybrid_env.options import OptionLibrary, SimulatedRobot, default_library_path
from hybrid_env.options.configurations import block_configuration, choose_grasp
from hybrid_env.scene import build_scene
from hybrid_env.strategies import run_episode

FIXED = {"iiwa14": (5, 78, 85), "iiwa7": (78, 85)}
"""Patch seeds whose designed grasp is out of joint 7's reach and an alternative is not."""
NO_GRASP = 79
"""The seed whose two grasps are each out of reach of one of the two reaches."""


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
    scene = build_scene(robot=robot, block_seed=NO_GRASP)
    index, reason = choose_grasp(library, reference_yaw, scene, 0)
    assert index is None
    assert reason.startswith("none of block 0's 2 grasps is reachable: grasp 0: turning")
    assert "grasp 1: turning 'grasp'" in reason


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
    env = gym.make(
        "hybrid_env/IiwaBlockAssembly-v0", block_seed=NO_GRASP, perception="exact"
    ).unwrapped
    env.reset(seed=0)
    sim = SimulatedRobot(env, OptionLibrary.load(default_library_path("iiwa14")))
    try:
        reach = sim.option("reach(grasp)")
        assert reach.goal is None
        assert reach.missing.startswith("none of block 0's 2 grasps is reachable")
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
