"""The control loop with the arm's joint sensors: exact sensors drive the controller exactly as
the simulator's state did before the sensors existed, noisy sensors read with the configured
noise, and one cycle of latency applies each torque one cycle later."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from hybrid_env.control import (
    CartesianImpedanceController,
    ControllerModelError,
    ControlLoop,
    JointSensors,
)
from hybrid_env.control.filters import filter_factor
from hybrid_env.scene import Scene, build_scene

SAMPLES = 8_000
"""Readings per noise statistic (1 - 10 % bounds hold far beyond 5 sigma at this count)."""


@pytest.fixture(scope="module")
def scene() -> Scene:
    return build_scene()


def started(scene: Scene) -> tuple[mujoco.MjData, CartesianImpedanceController]:
    data = mujoco.MjData(scene.model)
    scene.reset(data)
    controller = CartesianImpedanceController(scene.robot.model, scene.robot.tcp_frame)
    controller.reset(data.qpos[scene.arm_qpos], data.qvel[scene.arm_dof])
    return data, controller


class StepController:
    """Zero torque for five cycles, then 2 N·m on every joint."""

    def __init__(self) -> None:
        self._last = np.zeros(7)
        self.cycles = 0

    @property
    def last_torque(self) -> np.ndarray:
        return self._last.copy()

    def reset(self, q, qd=None, *, tau=None) -> None:
        self._last = np.zeros(7) if tau is None else np.array(tau, dtype=float)

    def compute(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        self.cycles += 1
        self._last = np.full(7, 2.0 if self.cycles > 5 else 0.0)
        return self._last.copy()


def test_exact_sensors_reproduce_the_simulator_state_loop(scene: Scene) -> None:
    """The loop as it was (the controller fed ``data.qpos``/``data.qvel``, its torque written at
    once) against the loop with its default sensors: equal torques and states, bit for bit."""
    trajectories = []
    for use_loop in (False, True):
        data, controller = started(scene)
        loop = ControlLoop(scene, controller)
        goal = controller.current("position") + np.array([0.05, -0.04, 0.03])
        torques, states = [], []
        for k in range(400):
            if k == 10:
                controller.set_reference(goal, controller.current("quaternion"))
            if use_loop:
                tau = loop.apply(data)
            else:
                tau = controller.compute(data.qpos[scene.arm_qpos], data.qvel[scene.arm_dof])
                data.ctrl[scene.arm_actuators] = tau
            mujoco.mj_step(scene.model, data)
            torques.append(tau)
            states.append(np.concatenate([data.qpos, data.qvel]))
        trajectories.append((np.array(torques), np.array(states)))
    (tau_a, x_a), (tau_b, x_b) = trajectories
    assert np.abs(tau_a).max() > 1.0
    assert np.max(np.abs(tau_a - tau_b)) <= 1e-12
    assert np.max(np.abs(x_a - x_b)) <= 1e-12


@pytest.mark.parametrize("latency", [0, 1])
def test_a_torque_step_acts_after_the_latency(scene: Scene, latency: int) -> None:
    data = mujoco.MjData(scene.model)
    scene.reset(data)
    controller = StepController()
    loop = ControlLoop(scene, controller, latency_cycles=latency)
    applied, computed = [], []
    for _ in range(10):
        computed.append(loop.apply(data)[0])
        applied.append(data.ctrl[scene.arm_actuators[0]])
        mujoco.mj_step(scene.model, data)
    first_computed = computed.index(2.0)
    assert first_computed == 5
    assert applied.index(2.0) == first_computed + latency
    assert applied[: 5 + latency] == [0.0] * (5 + latency)


def test_latency_other_than_one_cycle_is_refused(scene: Scene) -> None:
    with pytest.raises(ControllerModelError, match="latency_cycles must be 0 or 1, got 2"):
        ControlLoop(scene, StepController(), latency_cycles=2)


def test_sensor_noise_has_the_configured_spread(scene: Scene) -> None:
    """Position, derived-velocity and torque readings of an arm at rest: standard deviations
    within 10 % of the configured ones (the velocity's from the filter's noise gain)."""
    data = mujoco.MjData(scene.model)
    scene.reset(data)
    encoder, torque, time_constant = 1e-5, 0.1, 0.002
    sensors = JointSensors(
        scene.model,
        scene.arm_qpos,
        scene.arm_dof,
        encoder_noise=encoder,
        velocity_filter=time_constant,
        torque_noise=torque,
    )
    sensors.start(data, seed=7)
    q, qd, tau = (np.empty((SAMPLES, 7)) for _ in range(3))
    for k in range(SAMPLES):
        reading = sensors.read(data)
        q[k], qd[k], tau[k] = reading.q, reading.qd, reading.torque
    alpha = filter_factor(time_constant)
    dt = scene.model.opt.timestep
    qd_std = encoder * alpha * np.sqrt(2.0 / (2.0 - alpha)) / dt
    assert np.std(q, axis=0) == pytest.approx(np.full(7, encoder), rel=0.1)
    assert np.std(qd[100:], axis=0) == pytest.approx(np.full(7, qd_std), rel=0.1)
    assert np.std(tau, axis=0) == pytest.approx(np.full(7, torque), rel=0.1)
    assert np.abs(q.mean(axis=0) - data.qpos[scene.arm_qpos]).max() < 5 * encoder / np.sqrt(SAMPLES)
    again = JointSensors(scene.model, scene.arm_qpos, scene.arm_dof, encoder_noise=encoder)
    again.start(data, seed=7)
    assert np.array_equal(again.read(data).q, q[0])


def test_sensed_state_is_what_the_controller_read(scene: Scene) -> None:
    data, controller = started(scene)
    sensors = JointSensors(scene.model, scene.arm_qpos, scene.arm_dof, encoder_noise=1e-3)
    loop = ControlLoop(scene, controller, sensors)
    loop.start(data, seed=1)
    loop.apply(data)
    q, qd = loop.state(data)
    assert np.array_equal(q, loop.sensed.q) and np.array_equal(qd, loop.sensed.qd)
    assert 1e-5 < np.abs(q - data.qpos[scene.arm_qpos]).max() < 5e-3


def test_current_state_is_the_state_without_copies(scene: Scene) -> None:
    """``current`` gives ``state``'s numbers: views of the simulator's state with exact sensors
    (they follow the next physics step), the sensors' own arrays with noisy ones."""
    data, controller = started(scene)
    exact = ControlLoop(scene, controller)
    data.qvel[scene.arm_dof] = np.linspace(-0.3, 0.3, 7)
    q, qd = exact.current(data)
    for got, want in zip((q, qd), exact.state(data), strict=True):
        assert np.array_equal(got, want)
    assert np.shares_memory(q, data.qpos) and np.shares_memory(qd, data.qvel)
    mujoco.mj_step(scene.model, data)
    assert np.array_equal(q, data.qpos[scene.arm_qpos])
    sensors = JointSensors(scene.model, scene.arm_qpos, scene.arm_dof, encoder_noise=1e-3)
    noisy = ControlLoop(scene, controller, sensors)
    noisy.start(data, seed=2)
    noisy.apply(data)
    q, qd = noisy.current(data)
    assert q is noisy.sensed.q and qd is noisy.sensed.qd
    assert 1e-5 < np.abs(q - data.qpos[scene.arm_qpos]).max() < 5e-3
