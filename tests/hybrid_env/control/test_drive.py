"""The drives' joint-torque loop on the realistic robot (:mod:`hybrid_env.control.drive`).

A joint impedance of K = 40 N·m/rad holds each joint against Coulomb friction F_c only to
within F_c / K without the loop. With it the estimate integrates the spring torque K e while
the joint sticks (the module's derivation), so the static error falls to what the sensor noise
leaves (K e ≈ α σ² / (2 F_c), 5e-4 to 5e-3 N·m): the test asks for 10 % of F_c / K on every
joint (measured: at most 3.1 %). Switched off, the loop is today's realistic robot to the bit.
"""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from hybrid_env.control import JointImpedanceController
from hybrid_env.control.drive import DriveTorqueLoop
from hybrid_env.control.errors import GainError
from hybrid_env.robot_model import (
    DRIVE_TORQUE_FILTER,
    IDEAL,
    REALISTIC,
    RobotModel,
    RobotModelError,
    control_loop,
    power_up,
    robot_model,
)
from hybrid_env.safety import SafetyController
from hybrid_env.scene import Scene, build_scene

ROBOTS = ("iiwa14", "iiwa7")
STIFFNESS = 40.0
"""Joint stiffness (N·m/rad) of the holding impedance, the reach's nullspace order."""
STEP = np.array([0.05, -0.05, 0.05, -0.05, 0.05, -0.05, 0.05])
"""Joint reference step (rad)."""
NO_PAYLOAD = {"payload_mass": 0.0}
"""The realistic robot without its unknown payload (which a joint impedance would sag under)."""


def held(robot: str, model: RobotModel, steps: int, step: np.ndarray) -> tuple[Scene, np.ndarray]:
    """Joint impedance at :data:`STIFFNESS` after a reference ``step`` (rad) from home, run for
    ``steps`` cycles: the scene and, per cycle (axis 1) and joint (axis 2), the joint error
    (rad), the motor torque (N·m), the drive's estimate (N·m; zero without the loop) and the
    torque sensors' reading (N·m), stacked on axis 0."""
    scene = build_scene(robot=robot, robot_model=model)
    data = mujoco.MjData(scene.model)
    scene.reset(data)
    mujoco.mj_forward(scene.model, data)
    controller = JointImpedanceController(scene.robot.model, stiffness=STIFFNESS)
    loop = control_loop(scene, controller, model)
    power_up(loop, controller, data, 3)
    goal = data.qpos[scene.arm_qpos] + step
    controller.set_reference(goal)
    record = np.zeros((4, steps, 7))
    for k in range(steps):
        loop.step(data)
        record[0, k] = data.qpos[scene.arm_qpos] - goal
        record[1, k] = data.ctrl[scene.arm_actuators]
        if loop.drive is not None:
            record[2, k] = loop.drive.estimate
        record[3, k] = loop.sensed.torque
    return scene, record


@pytest.mark.parametrize("robot", ROBOTS)
def test_the_drive_loop_holds_a_joint_far_inside_f_c_over_k(robot: str) -> None:
    model = REALISTIC.model_copy(update=NO_PAYLOAD)
    scene, (error, *_) = held(robot, model, 4000, STEP)
    band = scene.model.dof_frictionloss[scene.arm_dof] / STIFFNESS
    without = held(robot, model.model_copy(update={"drive_torque_filter": None}), 4000, STEP)[1][0]
    ratio = np.round(np.abs(error[-1]) / band, 3)
    ratio_without = np.round(np.abs(without[-1]) / band, 3)
    print(f"{robot}: |e| / (F_c/K) with the loop {ratio}, without {ratio_without}")
    assert np.all(ratio < 0.1)
    assert ratio_without.max() > 0.5


@pytest.mark.parametrize("robot", ROBOTS)
def test_the_loop_is_stable_at_rest_with_sensor_noise(robot: str) -> None:
    """10 s at rest: the estimate stays inside the friction band (it random-walks there while
    the joint sticks, and does not grow), the joints within 1 mrad of their reference, and the
    torque the link feels (the sensor's reading) varies no more than the sensor's own noise."""
    scene, (error, motor, estimate, sensed) = held(
        robot, REALISTIC.model_copy(update=NO_PAYLOAD), 10_000, np.zeros(7)
    )
    friction = scene.model.dof_frictionloss[scene.arm_dof]
    first, second = np.abs(estimate[:5000]).max(0), np.abs(estimate[5000:]).max(0)
    print(f"{robot}: max |estimate| 0-5 s {np.round(first, 3)}, 5-10 s {np.round(second, 3)} N·m")
    print(f"  motor torque std {np.round(motor[5000:].std(0), 3)} N·m")
    assert np.all(second <= friction + 0.2)
    assert np.abs(error).max() < 1e-3
    assert motor[5000:].std(0).max() < 0.4
    spread = sensed[5000:].std(0)
    print(f"  sensed torque std {np.round(spread, 3)} N·m (sensor noise {REALISTIC.torque_noise})")
    assert np.all(spread < 1.2 * REALISTIC.torque_noise)


@pytest.mark.parametrize("robot", ROBOTS)
def test_with_the_loop_a_step_follows_the_ideal_robot(robot: str) -> None:
    """The link sees the command less the model's damping, as on the ideal robot: a 0.05 rad
    step of every joint follows the ideal robot's within 3 % of the step (without the loop the
    friction holds the joints 11-90 % of the step behind)."""
    ideal = held(robot, IDEAL, 2000, STEP)[1][0]
    model = REALISTIC.model_copy(update=NO_PAYLOAD)
    real = held(robot, model, 2000, STEP)[1][0]
    off = held(robot, model.model_copy(update={"drive_torque_filter": None}), 2000, STEP)[1][0]
    gap, gap_off = np.abs(real - ideal).max(0) / 0.05, np.abs(off - ideal).max(0) / 0.05
    print(
        f"{robot}: max |q - q_ideal| / step with {np.round(gap, 3)}, without {np.round(gap_off, 3)}"
    )
    assert np.all(gap < 0.03)
    assert gap_off.max() > 0.3


def test_switched_off_the_realistic_robot_is_the_loop_without_a_drive() -> None:
    """The realistic robot with ``drive_torque_filter=None`` steps as the loop did before the
    drive existed: its sensors, one cycle of latency, the command written to the motors."""
    model = REALISTIC.model_copy(update={"drive_torque_filter": None})
    scene = build_scene(robot="iiwa14", robot_model=model)
    runs = []
    for reference_loop in (False, True):
        data = mujoco.MjData(scene.model)
        scene.reset(data)
        mujoco.mj_forward(scene.model, data)
        controller = JointImpedanceController(scene.robot.model, stiffness=STIFFNESS)
        loop = control_loop(scene, controller, model)
        assert loop.drive is None
        power_up(loop, controller, data, 7)
        controller.set_reference(data.qpos[scene.arm_qpos] + STEP)
        sensors = loop.sensors
        for _ in range(500):
            if reference_loop:
                sensed = sensors.read(data)
                data.ctrl[scene.arm_actuators] = controller.last_torque
                controller.compute(sensed.q, sensed.qd)
                mujoco.mj_step(scene.model, data)
            else:
                loop.step(data)
        runs.append((data.qpos.copy(), data.qvel.copy(), data.ctrl.copy()))
    for mine, theirs in zip(*runs, strict=True):
        assert np.array_equal(mine, theirs)


def test_the_ideal_robot_has_no_drive_loop_and_the_realistic_one_has() -> None:
    scene = build_scene(robot="iiwa7")
    controller = JointImpedanceController(scene.robot.model, stiffness=STIFFNESS)
    assert control_loop(scene, controller, IDEAL).drive is None
    loop = control_loop(scene, controller, REALISTIC)
    assert loop.drive is not None and loop.kernel_addresses is None
    assert loop.drive.factor == pytest.approx(1.0 - np.exp(-0.001 / DRIVE_TORQUE_FILTER))


@pytest.mark.parametrize("value", [0.0, -0.005, float("nan"), float("inf"), "fast"])
def test_bad_drive_filters_are_refused(value: object) -> None:
    with pytest.raises(RobotModelError, match="drive_torque_filter"):
        robot_model({"drive_torque_filter": value})


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"time_constant": 0.0}, "time_constant"),
        ({"torque_limit": np.zeros(7)}, r"torque_limit\[0\]"),
        ({"damping": -np.ones(7)}, r"damping\[0\]"),
    ],
)
def test_bad_drive_parameters_are_refused(kwargs: dict[str, object], match: str) -> None:
    arguments: dict[str, object] = {
        "damping": np.ones(7),
        "torque_limit": np.full(7, 100.0),
        "time_constant": 0.005,
    }
    with pytest.raises(GainError, match=match):
        DriveTorqueLoop(**{**arguments, **kwargs})  # type: ignore[arg-type]  (test values)


def test_the_momentum_observer_sees_no_friction_through_the_drive_loop(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The safety controller's observer takes the commanded torque and the model's damping:
    with the drive loop the link sees just that, so a free motion (2 s of Cartesian sway, the
    encoder noise and the payload off to isolate the friction) leaves 99 % of its external
    torques below 0.6 N·m (measured 0.30-0.45 N·m on joints 1-2); without, the friction shows
    as 1.9-2.0 N·m of external torque there (measured 1.87, 2.04)."""
    samples: list[np.ndarray] = []
    observe = SafetyController.observe

    def recording(self: SafetyController, data: mujoco.MjData) -> None:
        observe(self, data)
        assert self.estimate is not None
        samples.append(self.estimate.tau_ext.copy())

    monkeypatch.setattr(SafetyController, "observe", recording)
    update = {"encoder_noise": 0.0, **NO_PAYLOAD}
    peaks = []
    for drive in (DRIVE_TORQUE_FILTER, None):
        samples.clear()
        model = REALISTIC.model_copy(update={**update, "drive_torque_filter": drive})
        env = gym.make(
            "hybrid_env/IiwaBlockAssembly-v0", robot_model=model, disable_env_checker=True
        ).unwrapped
        env.reset(seed=0)
        action = np.zeros(env.action_space.shape)
        for k in range(40):
            action[:3] = 0.3 * np.sin(k / 10.0 + np.arange(3))
            env.step(action)
        env.close()
        peaks.append(np.percentile(np.abs(np.array(samples[100:])), 99, axis=0))
    with_loop, without = peaks
    print(f"99 % |tau_ext| with the loop {np.round(with_loop, 2)}, without {np.round(without, 2)}")
    assert np.all(with_loop < 0.6)
    assert np.all(without[:2] > 3.0 * with_loop[:2])
