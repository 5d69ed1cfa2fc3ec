"""Joint impedance, the stiff PD position-control baseline, gravity compensation and the control
loop, in the simulated work cell at 1 kHz on both robots. Torque limits and the torque-rate limit
are checked at every step."""

from __future__ import annotations

import math
from types import SimpleNamespace

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from hybrid_env.control import (
    CartesianImpedanceController,
    ControllerModelError,
    ControlLoop,
    GainError,
    GravityCompensation,
    JointImpedanceController,
    JointStateError,
    OptionError,
    TargetError,
    position_controller,
)
from hybrid_env.scene import HOME_Q, Scene, build_scene
from skills import spatial

ROBOTS = ("iiwa14", "iiwa7")


@pytest.fixture(scope="module", params=ROBOTS)
def scene(request: pytest.FixtureRequest) -> Scene:
    return build_scene(robot=request.param)


def run(
    scene: Scene,
    data: mujoco.MjData,
    controller: JointImpedanceController | GravityCompensation,
    steps: int,
    *,
    joint_torque: np.ndarray | None = None,
    push_steps: int | None = None,
    reference=None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Run the loop; external joint torques (N·m) for the first ``push_steps`` steps.

    Returns:
        Commanded torques, joint positions and joint velocities after each step.
    """
    loop = ControlLoop(scene, controller)
    push_steps = steps if push_steps is None else push_steps
    previous = controller.last_torque
    tau, qpos, qvel = np.empty((steps, 7)), np.empty((steps, 7)), np.empty((steps, 7))
    for k in range(steps):
        data.qfrc_applied[:] = 0.0
        if joint_torque is not None and k < push_steps:
            data.qfrc_applied[scene.arm_dof] = joint_torque
        if reference is not None:
            reference(k)
        tau[k] = loop.apply(data)
        mujoco.mj_step(scene.model, data)
        qpos[k] = data.qpos[scene.arm_qpos]
        qvel[k] = data.qvel[scene.arm_dof]
    assert np.all(np.isfinite(tau))
    np.testing.assert_array_equal(controller.torque_limit, scene.robot.limits.torque)
    assert np.all(np.abs(tau) <= controller.torque_limit + 1e-9)
    steps = np.abs(np.diff(np.vstack([previous, tau]), axis=0))
    assert np.all(steps <= controller.delta_tau_max + 1e-9)
    return tau, qpos, qvel


def fresh(scene: Scene, q: np.ndarray | None = None) -> mujoco.MjData:
    data = mujoco.MjData(scene.model)
    scene.reset(data, q)
    return data


@pytest.mark.slow
def test_joint_impedance_static_stiffness(scene: Scene) -> None:
    stiffness = np.array([300.0, 300.0, 200.0, 200.0, 100.0, 50.0, 50.0])
    external = np.array([3.0, -3.0, 2.0, -2.0, 1.0, 0.5, -0.5])
    data = fresh(scene)
    controller = JointImpedanceController(scene.robot.model, stiffness=stiffness)
    controller.reset(HOME_Q)
    _, qpos, _ = run(scene, data, controller, 2000, joint_torque=external)
    deflection = qpos[-1] - HOME_Q
    print(
        f"{scene.robot.name} joint stiffness: deflection / (τ/K) = "
        f"{np.round(deflection / (external / stiffness), 4).tolist()}"
    )
    np.testing.assert_allclose(deflection, external / stiffness, rtol=0.02)


@pytest.mark.slow
def test_joint_impedance_step_is_well_damped(scene: Scene) -> None:
    data = fresh(scene)
    controller = JointImpedanceController(
        scene.robot.model,
        stiffness=200.0,
        damping_ratio=1.0,
    )
    controller.reset(HOME_Q)
    goal = HOME_Q + np.array([0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0])
    controller.set_reference(goal)
    _, qpos, _ = run(scene, data, controller, 1500)
    overshoot = (qpos[:, 3] - HOME_Q[3]).max() / 0.1 - 1.0
    print(
        f"{scene.robot.name} joint 4 step 0.1 rad at 200 N·m/rad: overshoot "
        f"{max(overshoot, 0.0) * 100:.2f} %, final error {abs(qpos[-1, 3] - goal[3]):.2e} rad"
    )
    assert overshoot < 0.05
    assert np.abs(qpos[-1] - goal).max() < 2e-3


def minimum_jerk(q0: np.ndarray, q1: np.ndarray, duration: float, t: float) -> tuple:
    s = t / duration
    shape = spatial.minimum_jerk(s)
    rate = spatial.minimum_jerk_rate(s) / duration
    return q0 + shape * (q1 - q0), rate * (q1 - q0)


@pytest.mark.slow
def test_stiff_position_control_tracks_a_joint_path(scene: Scene) -> None:
    data = fresh(scene)
    controller = position_controller(scene.robot.model, HOME_Q, delta_tau_max=1.0)
    controller.reset(HOME_Q)
    goal = HOME_Q + np.array([0.4, -0.3, 0.2, 0.3, -0.2, 0.3, 0.5])
    dt = scene.model.opt.timestep

    def reference(k: int) -> None:
        controller.set_reference(*minimum_jerk(HOME_Q, goal, 1.0, k * dt))

    _, qpos, _ = run(scene, data, controller, 1500, reference=reference)
    wanted = np.array([minimum_jerk(HOME_Q, goal, 1.0, (k + 1) * dt)[0] for k in range(1500)])
    error = np.abs(qpos - wanted).max()
    print(
        f"{scene.robot.name} stiff PD (ω = 100 rad/s): max joint tracking error "
        f"{error * 1e3:.2f} mrad, stiffness {np.round(controller.current('stiffness')).tolist()}"
    )
    assert error < 5e-3
    assert np.abs(qpos[-1] - goal).max() < 1e-3


@pytest.mark.slow
def test_gravity_compensation_holds_and_damps_a_push(scene: Scene) -> None:
    data = fresh(scene)
    controller = GravityCompensation(scene.robot.model, damping=2.0)
    controller.reset(HOME_Q)
    _, qpos, _ = run(scene, data, controller, 1000)
    assert np.abs(qpos[-1] - HOME_Q).max() < 1e-3
    _, qpos, qvel = run(scene, data, controller, 6000, joint_torque=np.full(7, 1.0), push_steps=300)
    print(
        f"{scene.robot.name} gravity compensation, d = 2 N·m·s/rad: moved "
        f"{np.abs(qpos[-1] - HOME_Q).max():.3f} rad, final speed {np.abs(qvel[-1]).max():.1e}"
    )
    assert np.abs(qpos[-1] - HOME_Q).max() > 0.05
    assert np.abs(qvel[-1]).max() < 5e-3


@pytest.mark.slow
def test_switching_controllers_is_bumpless(scene: Scene) -> None:
    data = fresh(scene)
    cartesian = CartesianImpedanceController(scene.robot.model, scene.robot.tcp_frame)
    loop = ControlLoop(scene, cartesian)
    loop.reset(data)
    cartesian.set_reference(
        cartesian.current("position") + np.array([0.0, 0.05, 0.0]),
        cartesian.current("quaternion"),
    )
    torques = [loop.step(data, 200)]
    for controller in (
        GravityCompensation(scene.robot.model, damping=2.0),
        JointImpedanceController(scene.robot.model, stiffness=100.0),
        cartesian,
    ):
        loop.switch(controller, data)
        for _ in range(200):
            torques.append(loop.step(data))
    steps = np.abs(np.diff(np.array(torques), axis=0))
    assert steps.max() <= 1.0 + 1e-9


def test_control_loop_reads_state_and_writes_ctrl() -> None:
    scene = build_scene(robot="iiwa7")
    data = fresh(scene, HOME_Q + 0.1)
    controller = GravityCompensation(scene.robot.model, delta_tau_max=math.inf)
    loop = ControlLoop(scene, controller)
    tau = loop.apply(data)
    expected = pin.rnea(
        scene.robot.model, scene.robot.model.createData(), HOME_Q + 0.1, np.zeros(7), np.zeros(7)
    )
    np.testing.assert_allclose(tau, expected, atol=1e-12)
    np.testing.assert_allclose(data.ctrl[scene.arm_actuators], expected, atol=1e-12)
    with pytest.raises(ControllerModelError, match="equal lengths"):
        ControlLoop(
            SimpleNamespace(
                model=scene.model,
                arm_qpos=scene.arm_qpos,
                arm_dof=scene.arm_dof[:6],
                arm_actuators=scene.arm_actuators,
            ),
            controller,
        )


@pytest.mark.parametrize(
    ("make", "error", "message"),
    [
        (
            lambda m: JointImpedanceController(m, stiffness=[1.0] * 6),
            GainError,
            r"joint stiffness must be one number or 7 numbers in \[0, inf\) N·m/rad, got shape",
        ),
        (
            lambda m: JointImpedanceController(m, stiffness=-5.0),
            GainError,
            r"joint stiffness = -5.0 is outside the accepted range \[0, inf\) N·m/rad",
        ),
        (
            lambda m: JointImpedanceController(m, stiffness=1.0, damping_ratio=math.nan),
            GainError,
            r"joint damping_ratio = nan",
        ),
        (
            lambda m: JointImpedanceController(m, stiffness=1.0, damping="modal"),
            OptionError,
            r"damping must be one of 'unit', 'inertia'; got 'modal'",
        ),
        (
            lambda m: position_controller(m, HOME_Q, natural_frequency=0.0),
            GainError,
            r"natural_frequency = 0.0 is outside the accepted range \(0, inf\) rad/s",
        ),
        (
            lambda m: position_controller(m, HOME_Q[:6]),
            JointStateError,
            r"q must be 7 finite numbers \(rad\)",
        ),
        (
            lambda m: GravityCompensation(m, damping=-1.0),
            GainError,
            r"damping = -1.0 is outside the accepted range \[0, inf\) N·m·s/rad",
        ),
        (
            lambda m: GravityCompensation(m, delta_tau_max=-1.0),
            GainError,
            r"delta_tau_max = -1.0 is outside the accepted range \(0, inf\] N·m per cycle",
        ),
        (
            lambda m: JointImpedanceController(m, stiffness=1.0).set_reference([0.0] * 7, [1.0]),
            TargetError,
            r"joint reference velocity must be 7 finite numbers \(rad/s\)",
        ),
    ],
)
def test_bad_joint_gains_raise_precise_errors(make, error: type, message: str) -> None:
    model = build_scene(robot="iiwa14").robot.model
    with pytest.raises(error, match=message):
        make(model)
