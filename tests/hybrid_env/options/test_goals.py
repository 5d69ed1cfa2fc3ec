"""Options for every block of a patch: configurations turned to each block's grasp, fine goals
carried over from the demonstrated block."""

from pathlib import Path

import gymnasium as gym
import numpy as np
import pinocchio as pin
import pytest

import hybrid_env  # noqa: F401  (registers the env ids)
from hybrid_env.grasping import grasp_tcp_in_block
from hybrid_env.options import OptionLibrary, SimulatedRobot, default_library_path
from hybrid_env.options.configurations import block_configuration
from skills import spatial as quat
from skills.errors import FileFormatError
from skills.spatial import pose_inverse, pose_multiply


@pytest.fixture(scope="module", params=["iiwa14", "iiwa7"])
def robot(request):
    env = gym.make(
        "hybrid_env/IiwaBlockAssembly-v0", robot=request.param, n_blocks=3, perception="exact"
    ).unwrapped
    env.reset(seed=0)
    sim = SimulatedRobot(env, OptionLibrary.load(default_library_path(request.param)))
    yield sim
    sim.close()
    env.close()


def _tcp(sim: SimulatedRobot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    model = sim.scene.robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    placement = data.oMf[sim.scene.robot.tcp_frame]
    return placement.translation.copy(), quat.from_matrix(placement.rotation)


@pytest.mark.parametrize("name", ["grasp", "assembly"])
def test_block_configurations_turn_the_hand_to_each_blocks_grasp(robot, name):
    stored = robot.library.store.get(name)
    stored_position, stored_quat = _tcp(robot, stored)
    patch = robot.scene.patch
    reference_yaw = robot.library.reference.spec.grasp_yaw
    limits = robot.scene.robot.limits
    for k in range(3):
        q, reason = block_configuration(robot.library, reference_yaw, robot.scene, k, name)
        assert q is not None, reason
        assert np.all(q >= limits.lower) and np.all(q <= limits.upper)
        np.testing.assert_allclose(q[:6], stored[:6])
        position, turned = _tcp(robot, q)
        # the TCP stays where it was (it lies on joint 7's axis) ...
        assert np.linalg.norm(position - stored_position) < 1e-6
        # ... and is turned about the vertical by the block's grasp yaw minus the reference's
        yaw = patch.blocks[patch.targets[k]].grasp_yaw - reference_yaw
        assert quat.angle_between(
            turned, quat.multiply(quat.about_z(yaw), stored_quat)
        ) < np.radians(0.01)


def test_fine_goals_keep_the_demonstrated_pose_relative_to_each_blocks_grasp(robot):
    skill = robot.library.fine["grasp"]
    relative = []
    for k in range(3):
        robot.env._current = k
        goal = (robot.fine_goal(skill), robot.fine_orientation(skill))
        grasp = pose_multiply(robot.scene.feeder_pose(k), grasp_tcp_in_block(robot.scene, k))
        relative.append(pose_multiply(pose_inverse(grasp), goal))
        if k == 0:
            # the demonstrated block at the default layout: the DMP's own goal
            np.testing.assert_allclose(goal[0], skill.dmp.goal_position, atol=1e-9)
            assert quat.angle_between(goal[1], skill.dmp.goal_quaternion) < 1e-6
    robot.env._current = 0
    for position, orientation in relative[1:]:
        np.testing.assert_allclose(position, relative[0][0], atol=1e-9)
        assert quat.angle_between(orientation, relative[0][1]) < 1e-6
    # the demonstration grasped within a few millimetres of the planned grasp
    assert np.linalg.norm(relative[0][0]) < 0.01


def test_a_reference_block_configuration_must_be_stored(tmp_path):
    source = default_library_path("iiwa14")
    text = source.read_text().replace("configurations: [grasp, assembly]", "configurations: [x]")
    text = text.replace("../", f"{source.parent.parent}/")
    bad = Path(tmp_path) / "library.yaml"
    bad.write_text(text)
    with pytest.raises(FileFormatError, match="reference_block configuration 'x' is not stored"):
        OptionLibrary.load(bad)
