"""The robot models: MuJoCo and Pinocchio agree; gravity compensation holds the arm."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from simtools import robot_contacts

from hybrid_env.errors import UnknownRobotError
from hybrid_env.robot import ROBOT_NAMES, Robot, arm_spec, read_limits
from hybrid_env.scene import build_scene


@pytest.fixture(scope="module", params=ROBOT_NAMES)
def scene(request):
    return build_scene(robot=request.param)


def test_pinocchio_agrees_with_mujoco_on_100_random_states(scene):
    model, robot = scene.model, scene.robot
    data = mujoco.MjData(model)
    rng = np.random.default_rng(7)
    full_m = np.zeros((model.nv, model.nv))
    jac_p = np.zeros((3, model.nv))
    jac_r = np.zeros((3, model.nv))
    finger_closed = model.jnt_range[model.dof_jntid[scene.finger_dof], 0]
    worst = np.zeros(6)
    for _ in range(100):
        q = rng.uniform(robot.limits.lower, robot.limits.upper)
        qd = rng.normal(scale=1.0, size=7)
        scene.reset(data, q)
        data.qpos[scene.finger_qpos] = finger_closed
        data.qvel[scene.arm_dof] = qd
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, full_m)
        mujoco.mj_jacSite(model, data, jac_p, jac_r, scene.tcp_site)
        position, quat = robot.tcp_pose(q)
        mj_rot = data.site_xmat[scene.tcp_site].reshape(3, 3)
        pin_rot = robot.data.oMf[robot.tcp_frame].rotation
        mass = pin.crba(robot.model, robot.data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        bias = pin.nonLinearEffects(robot.model, robot.data, q, qd)
        jac = pin.computeFrameJacobian(
            robot.model, robot.data, q, robot.tcp_frame, pin.LOCAL_WORLD_ALIGNED
        )
        dof = scene.arm_dof
        errors = [
            np.abs(position - data.site_xpos[scene.tcp_site]).max(),
            np.abs(pin_rot - mj_rot).max(),
            np.abs(jac[:3] - jac_p[:, dof]).max(),
            np.abs(jac[3:] - jac_r[:, dof]).max(),
            np.abs(mass - full_m[np.ix_(dof, dof)]).max(),
            np.abs(bias - data.qfrc_bias[dof]).max(),
        ]
        worst = np.maximum(worst, errors)
        assert abs(abs(np.dot(quat, _mat_quat(mj_rot))) - 1.0) < 1e-12
    assert np.all(worst < 1e-8), dict(
        zip(["pos", "rot", "Jp", "Jr", "M", "bias"], worst, strict=True)
    )


def _mat_quat(rot: np.ndarray) -> np.ndarray:
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot).ravel())
    return quat


def test_gravity_torques_hold_the_arm_still(scene):
    model, robot = scene.model, scene.robot
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    held = 0
    while held < 5:
        q = rng.uniform(0.6 * robot.limits.lower, 0.6 * robot.limits.upper)
        scene.reset(data, q)
        if robot_contacts(scene, data):
            continue
        finger = float(data.qpos[scene.finger_qpos])
        controller_model = Robot(robot.name, robot.base_position, finger_opening=finger)
        start = data.site_xpos[scene.tcp_site].copy()
        drift = 0.0
        for _ in range(2000):
            tau = pin.computeGeneralizedGravity(
                controller_model.model, controller_model.data, data.qpos[scene.arm_qpos]
            )
            data.ctrl[scene.arm_actuators] = tau
            mujoco.mj_step(model, data)
            drift = max(drift, float(np.linalg.norm(data.site_xpos[scene.tcp_site] - start)))
        assert drift < 1e-3, f"TCP drifted {drift * 1e3:.3f} mm from q = {q}"
        held += 1


def test_limits_are_read_from_the_model():
    for name in ROBOT_NAMES:
        model = arm_spec(name).compile()
        limits = read_limits(model)
        motor_range = model.actuator_ctrlrange[:7, 1]
        np.testing.assert_array_equal(limits.torque, motor_range)
        np.testing.assert_array_equal(limits.upper, model.jnt_range[:7, 1])
        assert limits.contains(np.zeros(7))
        assert not limits.contains(limits.upper + 0.01)
    iiwa7, iiwa14 = (read_limits(arm_spec(n).compile()) for n in ("iiwa7", "iiwa14"))
    # datasheet figures: iiwa 14 joint 1 carries 320 N·m, the iiwa 7 176 N·m; A4 85 vs 130 deg/s
    assert iiwa14.torque[0] == 320 and iiwa7.torque[0] == 176
    assert np.degrees(iiwa14.velocity[3]) == pytest.approx(75, abs=0.01)
    assert np.degrees(iiwa7.velocity[3]) == pytest.approx(130, abs=0.01)


def test_unknown_robot_names_the_accepted_values():
    with pytest.raises(UnknownRobotError, match=r"iiwa7, iiwa14"):
        Robot("ur5")
    with pytest.raises(ValueError, match="accepted values"):
        build_scene(robot="panda")
