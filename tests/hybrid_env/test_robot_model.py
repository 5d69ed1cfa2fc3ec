"""The realistic robot: its friction is the configured Coulomb + viscous law, its joint-torque
sensors read the drive's torque on the link, its unknown payload makes the impedance sag by
m g / K, and the envs take it as ``robot_model`` (the ideal robot leaving the model as it is)."""

from __future__ import annotations

import copy

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from hybrid_env.control import CartesianImpedanceController, ControlLoop, JointSensors
from hybrid_env.control.sensors import friction_forces
from hybrid_env.envs.arguments import EnvSpecError
from hybrid_env.robot_model import (
    IDEAL,
    PAYLOAD_COM,
    PAYLOAD_MASS,
    REALISTIC,
    RobotModel,
    RobotModelError,
    robot_model,
)
from hybrid_env.scene import Scene, build_scene

ROBOTS = ("iiwa14", "iiwa7")
VELOCITY = np.array([0.3, -0.2, 0.5, -0.4, 0.6, -0.5, 0.7])
"""Joint velocities (rad/s) at which the friction is measured."""
GRAVITY = 9.81
"""m/s²."""


@pytest.fixture(scope="module", params=ROBOTS)
def scenes(request: pytest.FixtureRequest) -> tuple[Scene, Scene]:
    """The ideal and the realistic work cell of one robot."""
    return build_scene(robot=request.param), build_scene(robot=request.param, robot_model=REALISTIC)


def moving(scene: Scene) -> mujoco.MjData:
    """The arm at home moving at :data:`VELOCITY`, gravity balanced by an applied torque."""
    data = mujoco.MjData(scene.model)
    scene.reset(data)
    data.qvel[scene.arm_dof] = VELOCITY
    mujoco.mj_forward(scene.model, data)
    data.qfrc_applied[scene.arm_dof] = data.qfrc_bias[scene.arm_dof]
    mujoco.mj_forward(scene.model, data)
    return data


def test_friction_is_the_configured_coulomb_and_viscous_law(scenes: tuple[Scene, Scene]) -> None:
    ideal, real = scenes
    limit = real.model.actuator_ctrlrange[real.arm_actuators, 1]
    law = -(
        REALISTIC.coulomb_fraction * limit * np.sign(VELOCITY)
        + REALISTIC.viscous_fraction * limit * VELOCITY
    )
    base = moving(ideal).qfrc_damper[ideal.arm_dof]
    data = moving(real)
    measured = (
        friction_forces(real.model, data)[real.arm_dof] + data.qfrc_damper[real.arm_dof] - base
    )
    print(
        f"{real.robot.name} friction law {np.round(law, 3)} N·m, measured {np.round(measured, 3)}"
    )
    assert measured == pytest.approx(law, rel=0.05)
    assert not np.any(friction_forces(ideal.model, moving(ideal)))


def test_torque_sensors_read_the_drive_torque_on_the_link(scenes: tuple[Scene, Scene]) -> None:
    _, real = scenes
    data = moving(real)
    data.ctrl[real.arm_actuators] = np.linspace(-3.0, 3.0, 7)
    mujoco.mj_forward(real.model, data)
    sensors = JointSensors(real.model, real.arm_qpos, real.arm_dof)
    friction = friction_forces(real.model, data)[real.arm_dof] + data.qfrc_damper[real.arm_dof]
    assert sensors.start(data).torque == pytest.approx(np.linspace(-3.0, 3.0, 7) + friction)


@pytest.mark.parametrize("robot", ROBOTS)
def test_unknown_payload_sags_the_tcp_by_m_g_over_k(robot: str) -> None:
    """The realistic robot's payload alone, the controller at 800 N/m: the TCP settles
    m g / K below its reference (the payload above the downward TCP adds no moment)."""
    stiffness = 800.0
    payload_only = RobotModel(name="payload", payload_mass=PAYLOAD_MASS, payload_com=PAYLOAD_COM)
    scene = build_scene(robot=robot, robot_model=payload_only)
    data = mujoco.MjData(scene.model)
    scene.reset(data)
    controller = CartesianImpedanceController(
        scene.robot.model, scene.robot.tcp_frame, stiffness=[stiffness] * 3 + [100.0] * 3
    )
    controller.reset(data.qpos[scene.arm_qpos], data.qvel[scene.arm_dof])
    reference = controller.current("position")
    ControlLoop(scene, controller).step(data, 2000)
    sag = reference[2] - data.site_xpos[scene.tcp_site][2]
    expected = PAYLOAD_MASS * GRAVITY / stiffness
    print(f"{robot}: sag {sag * 1e3:.3f} mm, m g / K {expected * 1e3:.3f} mm")
    assert sag == pytest.approx(expected, rel=0.05)


def test_the_ideal_robot_leaves_the_model_as_compiled(scenes: tuple[Scene, Scene]) -> None:
    ideal, real = scenes
    plain = build_scene(robot=ideal.robot.name)
    for name in ("dof_damping", "dof_frictionloss", "body_mass", "body_inertia", "body_ipos"):
        assert np.array_equal(getattr(ideal.model, name), getattr(plain.model, name))
    gripper = real.model.site_bodyid[real.tcp_site]
    assert real.model.body_mass[gripper] == pytest.approx(
        ideal.model.body_mass[gripper] + PAYLOAD_MASS
    )
    assert np.all(real.model.dof_frictionloss[real.arm_dof] > 0.0)


@pytest.mark.parametrize(
    ("value", "match"),
    [
        ("real", "unknown robot_model 'real'; accepted: ideal, realistic"),
        (3, "robot_model must be one of ideal, realistic"),
        ({"encoder_noise": -1.0}, "encoder_noise"),
        ({"latency_cycles": 2}, "latency_cycles"),
    ],
)
def test_bad_robot_models_are_refused(value: object, match: str) -> None:
    with pytest.raises(RobotModelError, match=match):
        robot_model(value)


def test_named_models() -> None:
    assert robot_model("ideal") is IDEAL and robot_model("realistic") is REALISTIC
    assert IDEAL.exact_sensing and not REALISTIC.exact_sensing
    assert robot_model({"torque_noise": 0.2}).torque_noise == 0.2


@pytest.mark.parametrize(
    "env_id", ["hybrid_env/IiwaBlockAssembly-v0", "hybrid_env/IiwaBlockAssemblyOptions-v0"]
)
def test_both_envs_take_the_robot_model(env_id: str) -> None:
    env = gym.make(env_id, robot_model="realistic", disable_env_checker=True)
    low = getattr(env.unwrapped, "low", env.unwrapped)
    assert low.robot_model is REALISTIC and low.loop.latency_cycles == 1
    assert np.all(low.model.dof_frictionloss[low.scene.arm_dof] > 0.0)
    with pytest.raises(EnvSpecError, match="unknown robot_model 'noisy'"):
        gym.make(env_id, robot_model="noisy", disable_env_checker=True)


def test_a_copy_of_the_realistic_env_steps_as_the_original() -> None:
    env = gym.make(
        "hybrid_env/IiwaBlockAssembly-v0", robot_model="realistic", disable_env_checker=True
    ).unwrapped
    env.reset(seed=4)
    action = np.array([0.5, -0.3, 0.2, 0.0, 0.1, 0.0, -1.0])
    env.step(action)
    clone = copy.deepcopy(env)
    for _ in range(3):
        a, b = env.step(action)[0], clone.step(action)[0]
        assert np.array_equal(a["observation"], b["observation"])
    assert np.array_equal(env.loop.sensed.torque, clone.loop.sensed.torque)
