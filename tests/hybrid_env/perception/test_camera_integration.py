"""The camera perceptions in the low-level env and the options that ask them.

With ``perception="camera"`` the env's perceived block and slot come from the overhead camera
within 3 mm of the truth (``camera_pose`` adds the yaw, within 2°); a block taken away before
the robot looks is not seen, and ``reach_pose(block)`` and with it the planning-only tree fail
with the camera's reason. A mount error is refused without a camera perception. Units: metres,
radians.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import hybrid_env  # noqa: F401  (registers the envs)
from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
from hybrid_env.options import OptionLibrary, SimulatedRobot, default_library_path
from hybrid_env.perception import ObjectNotSeenError, PerceptionSpecError
from hybrid_env.strategies import TREE_DIR
from skills.options import OptionStatus
from skills.tree import load_tree, run_tree

POSITION_TOLERANCE = 0.003
"""Largest perceived position error (m)."""
YAW_TOLERANCE = math.radians(2.0)
"""Largest perceived yaw error (rad) with ``camera_pose``."""


@pytest.fixture(scope="module")
def env() -> Iterator[IiwaBlockAssemblyEnv]:
    made = gym.make("hybrid_env/IiwaBlockAssembly-v0", perception="camera_pose").unwrapped
    made.reset(seed=0)
    yield made
    made.close()


def test_the_camera_perceives_block_and_slot(env: IiwaBlockAssemblyEnv) -> None:
    body = env.scene.block_bodies[0]
    truths = {
        "block": (env.data.xpos[body], env.data.xquat[body]),
        "slot": env.scene.target_pose(0),
    }
    for target, (position, quat) in truths.items():
        seen = env.perceive(target)
        assert seen.has_orientation
        assert np.linalg.norm(seen.position - position) < POSITION_TOLERANCE, target
        angle = 2.0 * math.acos(min(1.0, abs(float(seen.quat @ quat))))
        assert angle < YAW_TOLERANCE, (target, math.degrees(angle))


def test_a_block_taken_away_fails_the_option_and_the_tree(env: IiwaBlockAssemblyEnv) -> None:
    adr = env.scene.block_qpos[0]
    env.data.qpos[adr : adr + 3] = (5.0, 0.0, 0.02)
    mujoco.mj_forward(env.model, env.data)
    env.physics_step()
    with pytest.raises(ObjectNotSeenError, match="block 0: no top face"):
        env.perceive("block")
    sim = SimulatedRobot(env, OptionLibrary.load(default_library_path("iiwa14")))
    try:
        option = sim.option("reach_pose(block)")
        result = option.start()
        assert result.status is OptionStatus.FAILURE
        assert "reach_pose(block): not seen: block 0: no top face" in result.reason
        run = run_tree(load_tree(TREE_DIR / "planning_only.yaml", sim), max_ticks=200)
        assert not run.success
        assert "not seen: block 0: no top face" in run.reason
    finally:
        sim.close()


def test_a_mount_error_needs_a_camera_perception() -> None:
    message = r"camera_mount_error and camera_calibration apply to the camera perceptions"
    with pytest.raises(PerceptionSpecError, match=message):
        IiwaBlockAssemblyEnv(perception="exact", camera_mount_error=(0.01, 0, 0, 0, 0, 0))
