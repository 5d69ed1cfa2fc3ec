"""Cartesian impedance controller: the control law against a direct implementation, filters,
validation, and closed-loop behaviour in the simulated work cell at 1 kHz on both robots.

Every closed-loop test checks the commanded torques at every step: within the torque limits and
changing by at most ``delta_tau_max`` per step (the first step measured from the torque the
controller was reset with).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg

from hybrid_env.control import (
    CartesianImpedanceController,
    ControlError,
    ControllerModelError,
    ControlLoop,
    FilterFactors,
    GainError,
    JointStateError,
    OptionError,
    TargetError,
    TorqueLimiter,
    add_mujoco_payload,
    filter_factor,
    slerp_step,
    with_payload,
)
from hybrid_env.errors import HybridEnvError
from hybrid_env.scene import HOME_Q, Scene, build_scene

ROBOTS = ("iiwa14", "iiwa7")
GRIPPER_BODY = "robot/gripper/gripper"
ELBOW_BODY = "robot/link4"
NO_REFERENCE_FILTER = FilterFactors(reference=1.0)


@pytest.fixture(scope="module", params=ROBOTS)
def scene(request: pytest.FixtureRequest) -> Scene:
    return build_scene(robot=request.param)


def quat_of(matrix: np.ndarray) -> np.ndarray:
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(matrix).ravel())
    return quat


def rotation_vector(quat: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """World-frame rotation vector (rad) carrying ``reference`` onto ``quat``."""
    inverse = np.empty(4)
    error = np.empty(4)
    mujoco.mju_negQuat(inverse, reference)
    mujoco.mju_mulQuat(error, quat, inverse)
    vec = np.empty(3)
    mujoco.mju_quat2Vel(vec, error if error[0] >= 0 else -error, 1.0)
    return vec


@dataclass
class Trace:
    """What one closed-loop run recorded, per step (after the step)."""

    tau: np.ndarray
    tcp: np.ndarray
    quat: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    elbow: np.ndarray


def simulate(
    scene: Scene,
    data: mujoco.MjData,
    controller: CartesianImpedanceController,
    steps: int,
    *,
    force: np.ndarray | None = None,
    torque: np.ndarray | None = None,
    push_steps: int | None = None,
    reference=None,
) -> Trace:
    """Run ``steps`` physics steps with the controller; an external wrench at the TCP point
    (``force`` N, ``torque`` N·m, world axes) for the first ``push_steps`` steps (default all);
    ``reference(k)`` is called before step ``k`` to move the reference."""
    model = scene.model
    loop = ControlLoop(scene, controller)
    gripper = model.body(GRIPPER_BODY).id
    elbow = model.body(ELBOW_BODY).id
    zero = np.zeros(3)
    force = zero if force is None else np.asarray(force, dtype=float)
    torque = zero if torque is None else np.asarray(torque, dtype=float)
    push_steps = steps if push_steps is None else push_steps
    previous = controller.last_torque
    trace = Trace(
        np.empty((steps, 7)),
        np.empty((steps, 3)),
        np.empty((steps, 4)),
        np.empty((steps, 7)),
        np.empty((steps, 7)),
        np.empty((steps, 3)),
    )
    for k in range(steps):
        data.qfrc_applied[:] = 0.0
        if k < push_steps:
            mujoco.mj_applyFT(
                model,
                data,
                force,
                torque,
                data.site_xpos[scene.tcp_site],
                gripper,
                data.qfrc_applied,
            )
        if reference is not None:
            reference(k)
        trace.tau[k] = loop.apply(data)
        mujoco.mj_step(model, data)
        trace.tcp[k] = data.site_xpos[scene.tcp_site]
        mujoco.mju_mat2Quat(trace.quat[k], data.site_xmat[scene.tcp_site])
        trace.qpos[k] = data.qpos[scene.arm_qpos]
        trace.qvel[k] = data.qvel[scene.arm_dof]
        trace.elbow[k] = data.xpos[elbow]
    assert_torques_valid(trace.tau, previous, controller)
    return trace


def assert_torques_valid(
    tau: np.ndarray, previous: np.ndarray, controller: CartesianImpedanceController
) -> None:
    """Torque saturation and the torque-rate limit hold at every step."""
    assert np.all(np.isfinite(tau))
    assert np.all(np.abs(tau) <= controller.torque_limit + 1e-9)
    steps = np.diff(np.vstack([previous, tau]), axis=0)
    assert np.all(np.abs(steps) <= controller.delta_tau_max + 1e-9)


def start(scene: Scene, q: np.ndarray | None = None, **kwargs) -> tuple:
    """A fresh MjData at ``q`` (default home) and a controller reset there."""
    data = mujoco.MjData(scene.model)
    scene.reset(data, q)
    controller = CartesianImpedanceController(scene.robot.model, scene.robot.tcp_frame, **kwargs)
    controller.reset(data.qpos[scene.arm_qpos], data.qvel[scene.arm_dof])
    return data, controller


# --- the control law -------------------------------------------------------------------------


def direct_law(
    model: pin.Model,
    frame: int,
    q: np.ndarray,
    qd: np.ndarray,
    *,
    stiffness: np.ndarray,
    ratio: np.ndarray,
    ns_stiffness: float,
    ns_ratio: float,
    q_ns: np.ndarray,
    position: np.ndarray,
    quat: np.ndarray,
    twist: np.ndarray,
    wrench: np.ndarray,
    damping: str,
    projector: str,
) -> np.ndarray:
    """The impedance law written out with dense matrices and no shortcuts."""
    data = model.createData()
    n = model.nv
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    nle = pin.rnea(model, data, q, qd, np.zeros(n))
    J = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
    pin.framesForwardKinematics(model, data, q)
    placement = data.oMf[frame]
    reference = np.empty(9)
    mujoco.mju_quat2Mat(reference, quat)
    error = np.concatenate(
        [position - placement.translation, pin.log3(reference.reshape(3, 3) @ placement.rotation.T)]
    )
    Minv = np.linalg.inv(M)
    Lambda = np.linalg.inv(J @ Minv @ J.T)
    if damping == "unit":
        D = np.diag(2.0 * ratio * np.sqrt(stiffness))
        D_ns = 2.0 * ns_ratio * np.sqrt(ns_stiffness) * np.eye(n)
    else:
        lam, Phi = scipy.linalg.eigh(np.diag(stiffness), Lambda)
        D1 = 2.0 * Lambda @ Phi @ np.diag(np.sqrt(np.maximum(lam, 0.0))) @ Phi.T @ Lambda
        D = np.diag(np.sqrt(ratio)) @ D1 @ np.diag(np.sqrt(ratio))
        D_ns = np.diag(2.0 * ns_ratio * np.sqrt(ns_stiffness / np.diag(Minv)))
    if projector == "dynamic":
        N = np.eye(n) - J.T @ Lambda @ J @ Minv
    else:
        N = np.eye(n) - J.T @ np.linalg.pinv(J).T
    tau_ns = ns_stiffness * (q_ns - q) - D_ns @ qd
    return J.T @ (stiffness * error + wrench + D @ (twist - J @ qd)) + N @ tau_ns + nle


@pytest.mark.parametrize("damping", ["inertia", "unit"])
@pytest.mark.parametrize("projector", ["dynamic", "kinematic"])
def test_law_matches_direct_implementation(damping: str, projector: str) -> None:
    scene = build_scene(robot="iiwa14")
    model, frame = scene.robot.model, scene.robot.tcp_frame
    rng = np.random.default_rng(3)
    gains = {
        "stiffness": np.array([800.0, 1200.0, 500.0, 60.0, 90.0, 40.0]),
        "ratio": np.array([1.0, 0.7, 1.2, 0.9, 1.0, 0.8]),
        "ns_stiffness": 12.0,
        "ns_ratio": 0.8,
    }
    controller = CartesianImpedanceController(
        model,
        frame,
        stiffness=gains["stiffness"],
        damping_ratio=gains["ratio"],
        nullspace_stiffness=gains["ns_stiffness"],
        nullspace_damping_ratio=gains["ns_ratio"],
        damping=damping,
        nullspace_projector=projector,
        filters=FilterFactors.unfiltered(),
        delta_tau_max=math.inf,
        torque_limit=np.full(7, 1e6),
    )
    for _ in range(5):
        q = HOME_Q + rng.uniform(-0.3, 0.3, 7)
        qd = rng.uniform(-0.5, 0.5, 7)
        targets = {
            "q_ns": HOME_Q + rng.uniform(-0.2, 0.2, 7),
            "position": scene.robot.tcp_pose(q)[0] + rng.uniform(-0.05, 0.05, 3),
            "quat": -quat_normalised(scene.robot.tcp_pose(q)[1] + rng.uniform(-0.2, 0.2, 4)),
            "twist": rng.uniform(-0.2, 0.2, 6),
            "wrench": rng.uniform(-5.0, 5.0, 6),
        }
        controller.reset(q, qd)
        controller.set_reference(targets["position"], targets["quat"], targets["twist"])
        controller.set_nullspace(configuration=targets["q_ns"])
        controller.set_wrench(targets["wrench"])
        tau = controller.compute(q, qd)
        expected = direct_law(
            model, frame, q, qd, damping=damping, projector=projector, **gains, **targets
        )
        np.testing.assert_allclose(tau, expected, rtol=1e-5, atol=1e-3)


def quat_normalised(quat: np.ndarray) -> np.ndarray:
    return quat / np.linalg.norm(quat)


def test_error_is_world_rotation_vector_and_antipodal_safe() -> None:
    scene = build_scene(robot="iiwa14")
    controller = CartesianImpedanceController(
        scene.robot.model,
        scene.robot.tcp_frame,
        filters=FilterFactors.unfiltered(),
        delta_tau_max=math.inf,
    )
    q = HOME_Q.copy()
    controller.reset(q)
    position, quat = scene.robot.tcp_pose(q)
    about_z = np.array([math.cos(0.15), 0.0, 0.0, math.sin(0.15)])
    reference = np.empty(4)
    mujoco.mju_mulQuat(reference, about_z, quat)
    torques = []
    for sign in (1.0, -1.0):
        controller.reset(q)
        controller.set_reference(position, sign * reference)
        torques.append(controller.compute(q, np.zeros(7)))
        np.testing.assert_allclose(controller.error, [0, 0, 0, 0, 0, 0.3], atol=1e-12)
    np.testing.assert_allclose(torques[0], torques[1], atol=1e-12)


def test_modal_damping_is_critical_per_mode() -> None:
    """With ζ = 1 the closed-form design damps each mode of Λẍ + Dẋ + Kx = 0 critically."""
    scene = build_scene(robot="iiwa7")
    model, frame = scene.robot.model, scene.robot.tcp_frame
    stiffness = np.array([1500.0, 700.0, 300.0, 150.0, 40.0, 90.0])
    controller = CartesianImpedanceController(
        model,
        frame,
        stiffness=stiffness,
        nullspace_stiffness=0.0,
        filters=FilterFactors.unfiltered(),
        delta_tau_max=math.inf,
        torque_limit=np.full(7, 1e6),
    )
    q = HOME_Q + 0.1
    controller.reset(q)
    data = model.createData()
    J = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
    Lambda = np.linalg.inv(J @ np.linalg.inv(pin.crba(model, data, q)) @ J.T)
    lam, Phi = scipy.linalg.eigh(np.diag(stiffness), Lambda)
    D = np.empty((6, 6))
    for i in range(6):
        qd = np.linalg.pinv(J) @ np.eye(6)[i]
        damping_torque = controller.compute(q, qd) - pin.rnea(model, data, q, qd, np.zeros(7))
        D[:, i] = -np.linalg.pinv(J.T) @ damping_torque
    np.testing.assert_allclose(Phi.T @ D @ Phi, np.diag(2.0 * np.sqrt(lam)), atol=1e-3)


# --- filters and limits ----------------------------------------------------------------------


def test_targets_are_filtered_at_the_given_factor() -> None:
    scene = build_scene(robot="iiwa14")
    factors = FilterFactors(reference=0.2, gains=0.01, nullspace=0.05, wrench=0.5)
    controller = CartesianImpedanceController(
        scene.robot.model, scene.robot.tcp_frame, filters=factors
    )
    q = HOME_Q.copy()
    controller.reset(q)
    k0 = controller.current("stiffness")
    position = controller.current("position")
    controller.set_stiffness([2000.0] * 3 + [50.0] * 3)
    controller.set_reference(position + np.array([0.1, 0, 0]), controller.current("quaternion"))
    controller.set_wrench([4.0, 0, 0, 0, 0, 0])
    controller.set_nullspace(configuration=q + 0.1)
    controller.compute(q, np.zeros(7))
    np.testing.assert_allclose(
        controller.current("stiffness"), k0 + 0.01 * (controller.target("stiffness") - k0)
    )
    np.testing.assert_allclose(controller.current("position"), position + np.array([0.02, 0, 0]))
    np.testing.assert_allclose(controller.current("wrench"), [2.0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(controller.current("nullspace_configuration"), q + 0.005)
    assert filter_factor(0.0) == 1.0
    assert filter_factor(0.0095, 0.001) == pytest.approx(0.1, abs=2e-3)


def test_slerp_step_takes_the_short_way() -> None:
    current = np.array([1.0, 0.0, 0.0, 0.0])
    target = np.array([math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)])
    for sign in (1.0, -1.0):
        q = current.copy()
        slerp_step(q, sign * target, 0.5, np.empty(3))
        np.testing.assert_allclose(q, [math.cos(math.pi / 8), 0, 0, math.sin(math.pi / 8)])


def test_torque_limiter_bounds_rate_and_magnitude() -> None:
    limiter = TorqueLimiter(np.array([10.0, 5.0]), 1.0)
    limiter.reset(np.array([9.5, -20.0]))
    np.testing.assert_allclose(limiter.last, [9.5, -5.0])
    np.testing.assert_allclose(limiter(np.array([30.0, 0.0])), [10.0, -4.0])
    np.testing.assert_allclose(limiter(np.array([9.8, -4.2])), [9.8, -4.2])


# --- validation ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "error", "words"),
    [
        ({"stiffness": [1000.0] * 5}, GainError, ["stiffness", "6 numbers", "shape (5,)"]),
        ({"stiffness": 500.0}, GainError, ["stiffness", "6 numbers"]),
        ({"stiffness": [-1.0, 0, 0, 0, 0, 0]}, GainError, ["stiffness[0]", "[0, 5000]"]),
        ({"stiffness": [0, 0, 0, 0, 0, 400.0]}, GainError, ["rotational stiffness[2]", "300"]),
        ({"stiffness": [0, math.nan, 0, 0, 0, 0]}, GainError, ["stiffness[1]", "nan"]),
        ({"damping_ratio": -0.5}, GainError, ["damping_ratio = -0.5", "[0, inf)"]),
        ({"damping_ratio": [1.0, 1.0]}, GainError, ["damping_ratio", "shape (2,)"]),
        ({"nullspace_stiffness": math.inf}, GainError, ["nullspace_stiffness = inf", "N·m/rad"]),
        ({"nullspace_damping_ratio": [1.0] * 6}, GainError, ["nullspace_damping_ratio"]),
        ({"delta_tau_max": 0.0}, GainError, ["delta_tau_max = 0.0", "(0, inf]"]),
        ({"delta_tau_max": [1.0] * 6 + [-1.0]}, GainError, ["delta_tau_max[6] = -1.0"]),
        ({"max_wrench": -1.0}, GainError, ["max_wrench = -1.0", "(0, inf]"]),
        ({"torque_limit": [1.0] * 6}, GainError, ["torque_limit", "shape (6,)"]),
        ({"damping": "critical"}, OptionError, ["damping", "'inertia'", "'critical'"]),
        ({"nullspace_projector": "svd"}, OptionError, ["nullspace_projector", "'dynamic'"]),
    ],
)
def test_bad_gains_raise_precise_errors(kwargs: dict, error: type, words: list[str]) -> None:
    scene = build_scene(robot="iiwa7")
    with pytest.raises(error) as info:
        CartesianImpedanceController(scene.robot.model, scene.robot.tcp_frame, **kwargs)
    assert isinstance(info.value, ValueError)
    assert isinstance(info.value, HybridEnvError)
    assert isinstance(info.value, ControlError)
    for word in words:
        assert word in str(info.value)


def test_bad_runtime_targets_raise_precise_errors() -> None:
    scene = build_scene(robot="iiwa7")
    controller = CartesianImpedanceController(scene.robot.model, scene.robot.tcp_frame)
    with pytest.raises(TargetError, match="reference quaternion must have a non-zero norm"):
        controller.set_reference([0.5, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0])
    with pytest.raises(TargetError, match=r"reference position must be 3 finite numbers \(m\)"):
        controller.set_reference([0.5, math.inf, 1.0], [1.0, 0.0, 0.0, 0.0])
    with pytest.raises(TargetError, match="reference twist must be 6"):
        controller.set_reference([0.5, 0.0, 1.0], [1.0, 0.0, 0.0, 0.0], [0.0] * 3)
    with pytest.raises(TargetError, match="wrench must be 6 finite numbers"):
        controller.set_wrench([1.0, 2.0])
    with pytest.raises(TargetError, match="nullspace configuration must be 7"):
        controller.set_nullspace(configuration=[0.0] * 6)
    with pytest.raises(GainError, match=r"nullspace_stiffness = -1.0 is outside .* \[0, inf\)"):
        controller.set_nullspace(stiffness=-1.0)
    with pytest.raises(JointStateError, match=r"q must be 7 finite numbers \(rad\)"):
        controller.reset([0.0] * 8)
    with pytest.raises(OptionError, match="name must be one of"):
        controller.current("gain")
    with pytest.raises(ControllerModelError, match="frame_id must be in"):
        CartesianImpedanceController(scene.robot.model, 10_000)
    with pytest.raises(GainError, match=r"filter factor 'gains' = 0.0 .* \(0, 1\]"):
        FilterFactors(gains=0.0)
    with pytest.raises(GainError, match=r"filter factor 'reference' = 1\.5"):
        FilterFactors(reference=1.5)


# --- payloads --------------------------------------------------------------------------------


def test_payload_helpers_add_the_same_gravity_load() -> None:
    """``with_payload`` (Pinocchio) and ``add_mujoco_payload`` (MuJoCo) change the gravity
    torques by Jᵀ m g at the TCP."""
    scene = build_scene(robot="iiwa14")
    robot, model = scene.robot, scene.model
    q = HOME_Q + 0.2
    mass = 2.0
    loaded = with_payload(robot.model, mass, [0.0, 0.0, 0.0], robot.tcp_frame)
    J = pin.computeFrameJacobian(
        robot.model, robot.model.createData(), q, robot.tcp_frame, pin.LOCAL_WORLD_ALIGNED
    )
    expected = J[:3].T @ np.array([0.0, 0.0, mass * 9.81])
    zero = np.zeros(7)
    before = pin.rnea(robot.model, robot.model.createData(), q, zero, zero)
    after = pin.rnea(loaded, loaded.createData(), q, zero, zero)
    np.testing.assert_allclose(after - before, expected, atol=1e-9)
    assert robot.model.inertias[7].mass == pytest.approx(loaded.inertias[7].mass - mass)

    data = mujoco.MjData(model)
    scene.reset(data, q)
    bias_before = data.qfrc_bias[scene.arm_dof].copy()
    body = model.site_bodyid[scene.tcp_site]
    add_mujoco_payload(model, body, mass, model.site_pos[scene.tcp_site])
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.qfrc_bias[scene.arm_dof] - bias_before, expected, atol=1e-9)
    with pytest.raises(ControllerModelError, match="payload mass"):
        with_payload(robot.model, -1.0, [0, 0, 0], robot.tcp_frame)
    with pytest.raises(ControllerModelError, match="fixed to the universe"):
        with_payload(robot.model, 1.0, [0, 0, 0], 0)


# --- closed loop in the work cell ------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("stiffness", [200.0, 500.0, 1000.0])
def test_static_translational_stiffness(scene: Scene, stiffness: float) -> None:
    steps = {200.0: 3000, 500.0: 2000, 1000.0: 1500}[stiffness]
    for axis in range(3):
        data, controller = start(
            scene, stiffness=[stiffness] * 3 + [100.0] * 3, nullspace_stiffness=1.0
        )
        force = 10.0 * np.eye(3)[axis]
        trace = simulate(scene, data, controller, steps, force=force)
        displacement = trace.tcp[-1] - controller.current("position")
        expected = 10.0 / stiffness
        print(
            f"{scene.robot.name} K={stiffness:g} N/m axis {axis}: displacement "
            f"{displacement[axis] * 1e3:.3f} mm, F/K {expected * 1e3:.3f} mm, error "
            f"{(displacement[axis] / expected - 1) * 100:+.2f} %"
        )
        assert displacement[axis] == pytest.approx(expected, rel=0.05)
        assert np.linalg.norm(np.delete(displacement, axis)) < 0.05 * expected


@pytest.mark.slow
@pytest.mark.parametrize("stiffness", [20.0, 50.0])
def test_static_rotational_stiffness(scene: Scene, stiffness: float) -> None:
    for axis in range(3):
        data, controller = start(
            scene, stiffness=[1000.0] * 3 + [stiffness] * 3, nullspace_stiffness=1.0
        )
        trace = simulate(scene, data, controller, 2000, torque=np.eye(3)[axis])
        rotation = rotation_vector(trace.quat[-1], controller.current("quaternion"))
        expected = 1.0 / stiffness
        print(
            f"{scene.robot.name} K_rot={stiffness:g} N·m/rad axis {axis}: rotation "
            f"{rotation[axis]:.5f} rad, τ/K {expected:.5f} rad, error "
            f"{(rotation[axis] / expected - 1) * 100:+.2f} %"
        )
        assert rotation[axis] == pytest.approx(expected, rel=0.05)
        assert np.linalg.norm(np.delete(rotation, axis)) < 0.05 * expected


@pytest.mark.slow
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_step_response(scene: Scene, axis: int) -> None:
    """5 cm reference step, ζ = 1 (inertia design), reference filter off, K = 1500 N/m."""
    data, controller = start(
        scene, stiffness=[1500.0] * 3 + [100.0] * 3, filters=NO_REFERENCE_FILTER
    )
    start_position = controller.current("position")
    goal = start_position + 0.05 * np.eye(3)[axis]
    controller.set_reference(goal, controller.current("quaternion"))
    trace = simulate(scene, data, controller, 1200)
    error = np.linalg.norm(trace.tcp - goal, axis=1)
    outside = np.flatnonzero(error > 1e-3)
    settle = (outside[-1] + 1) * scene.model.opt.timestep
    overshoot = max(0.0, (trace.tcp[:, axis] - start_position[axis]).max() - 0.05) / 0.05
    print(
        f"{scene.robot.name} step along axis {axis}: settles within 1 mm after {settle:.3f} s, "
        f"overshoot {overshoot * 100:.2f} %"
    )
    assert settle < 1.0
    assert overshoot < 0.05


def assert_stable(trace: Trace, controller: CartesianImpedanceController, label: str) -> None:
    deviation = np.linalg.norm(trace.tcp - controller.current("position"), axis=1)
    print(
        f"{label}: largest TCP deviation {deviation.max() * 1e3:.2f} mm, after 10 s "
        f"{deviation[-1] * 1e3:.4f} mm, joint speeds in the last 0.5 s below "
        f"{np.abs(trace.qvel[-500:]).max():.1e} rad/s"
    )
    assert np.all(np.isfinite(trace.qvel))
    assert np.abs(trace.qvel[-500:]).max() < 1e-2
    assert np.linalg.norm(trace.tcp[-1] - controller.current("position")) < 1e-3


@pytest.mark.slow
def test_stable_at_high_stiffness(scene: Scene) -> None:
    data, controller = start(scene, stiffness=[2000.0] * 3 + [300.0] * 3)
    trace = simulate(
        scene,
        data,
        controller,
        10_000,
        force=[20.0, -10.0, 15.0],
        torque=[1.0, 2.0, -1.0],
        push_steps=300,
    )
    assert_stable(trace, controller, f"{scene.robot.name} 2000 N/m, 300 N·m/rad, pushed")


@pytest.mark.slow
def test_stable_near_singular_configuration(scene: Scene) -> None:
    """Elbow almost straight (joint 4 at -0.01 rad: the 6×7 Jacobian's condition number is about
    1200), 2000 N/m and 300 N·m/rad, pushed."""
    q = np.array([0.0, 0.3, 0.0, -0.01, 0.0, 0.6, 0.0])
    data, controller = start(scene, q, stiffness=[2000.0] * 3 + [300.0] * 3)
    trace = simulate(scene, data, controller, 10_000, force=[5.0, 10.0, -10.0], push_steps=300)
    assert_stable(trace, controller, f"{scene.robot.name} near singular, pushed")


@pytest.mark.slow
def test_stable_in_gravity_compensation_while_pushed(scene: Scene) -> None:
    """Zero stiffness (kinesthetic teaching): nudged by a hand, the arm moves off and drifts;
    passive, its kinetic energy never grows after the hand lets go."""
    data, controller = start(scene, stiffness=[0.0] * 6, nullspace_stiffness=0.0)
    push = 300
    trace = simulate(scene, data, controller, 10_000, force=[0.0, 2.0, 1.0], push_steps=push)
    model = scene.robot.model
    pdata = model.createData()
    energy = np.array(
        [
            0.5 * qd @ pin.crba(model, pdata, q) @ qd
            for q, qd in zip(trace.qpos[push - 1 :: 10], trace.qvel[push - 1 :: 10], strict=True)
        ]
    )
    moved = np.linalg.norm(trace.tcp[-1] - controller.current("position"))
    print(
        f"{scene.robot.name} gravity compensation: nudged 2.2 N for 0.3 s, drifted "
        f"{moved * 100:.1f} cm in 10 s, kinetic energy {energy[0] * 1e3:.2f} mJ at release, "
        f"{energy.max() * 1e3:.2f} mJ peak after, {energy[-1] * 1e3:.2f} mJ at the end"
    )
    assert np.all(np.isfinite(trace.qvel))
    assert moved > 0.02
    assert energy.max() <= 1.02 * energy[0]
    assert energy[-1] < energy[0]


def self_motion(scene: Scene, q: np.ndarray, length: float) -> np.ndarray:
    """A configuration with the same TCP pose reached by moving ``length`` (rad, joint-space arc)
    along the self-motion manifold, joint 3 increasing."""
    model, frame = scene.robot.model, scene.robot.tcp_frame
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    goal = data.oMf[frame].copy()
    q = q.copy()
    for _ in range(int(length / 0.01)):
        J = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
        direction = np.linalg.svd(J)[2][-1]
        q += 0.01 * np.sign(direction[2]) * direction
        for _ in range(3):
            pin.framesForwardKinematics(model, data, q)
            current = data.oMf[frame]
            error = np.concatenate(
                [
                    goal.translation - current.translation,
                    pin.log3(goal.rotation @ current.rotation.T),
                ]
            )
            J = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
            q += np.linalg.pinv(J) @ error
    return q


@pytest.mark.slow
def test_nullspace_moves_the_elbow_not_the_tcp(scene: Scene) -> None:
    """A nullspace configuration 0.6 rad along the self-motion manifold: the elbow goes there,
    the TCP stays put."""
    data, controller = start(scene)
    position, quat = controller.current("position"), controller.current("quaternion")
    elbow_body = scene.model.body(ELBOW_BODY).id
    elbow_start = data.xpos[elbow_body].copy()
    q_ns = self_motion(scene, HOME_Q, 0.6)
    goal = mujoco.MjData(scene.model)
    scene.reset(goal, q_ns)
    controller.set_nullspace(configuration=q_ns)
    trace = simulate(scene, data, controller, 3000)
    elbow = np.linalg.norm(trace.elbow[-1] - elbow_start)
    tcp = np.linalg.norm(trace.tcp - position, axis=1).max()
    angle = max(np.linalg.norm(rotation_vector(qt, quat)) for qt in trace.quat)
    print(
        f"{scene.robot.name} nullspace: elbow moved {elbow * 100:.1f} cm, TCP within "
        f"{tcp * 1e3:.3f} mm and {math.degrees(angle):.3f} deg"
    )
    assert elbow > 0.05
    assert np.linalg.norm(trace.elbow[-1] - goal.xpos[elbow_body]) < 2e-3
    assert tcp < 1e-3
    assert angle < math.radians(0.5)


def circle_tracking(
    scene: Scene, feedforward: bool, revolutions: float = 2.0
) -> tuple[float, float]:
    """RMS and max TCP position error (m) on a 10 cm circle at 0.2 m/s in the horizontal plane,
    over the second half of the run."""
    radius, speed = 0.1, 0.2
    omega = speed / radius
    data, controller = start(scene)
    centre = controller.current("position") - np.array([radius, 0.0, 0.0])
    quat = controller.current("quaternion")
    dt = scene.model.opt.timestep
    steps = int(revolutions * 2.0 * math.pi / omega / dt)

    def on_circle(t: float) -> np.ndarray:
        return centre + radius * np.array([math.cos(omega * t), math.sin(omega * t), 0.0])

    def reference(k: int) -> None:
        t = k * dt
        twist = speed * np.array([-math.sin(omega * t), math.cos(omega * t), 0, 0, 0, 0])
        controller.set_reference(on_circle(t), quat, twist if feedforward else None)

    trace = simulate(scene, data, controller, steps, reference=reference)
    wanted = np.array([on_circle((k + 1) * dt) for k in range(steps)])
    error = np.linalg.norm(trace.tcp - wanted, axis=1)[steps // 2 :]
    return float(np.sqrt(np.mean(error**2))), float(error.max())


@pytest.mark.slow
def test_circle_tracking(scene: Scene) -> None:
    rms, worst = circle_tracking(scene, feedforward=True)
    rms_plain, worst_plain = circle_tracking(scene, feedforward=False)
    print(
        f"{scene.robot.name} circle r=10 cm at 0.2 m/s, K=1000 N/m: with twist feed-forward "
        f"RMS {rms * 1e3:.2f} mm, max {worst * 1e3:.2f} mm; without RMS "
        f"{rms_plain * 1e3:.2f} mm, max {worst_plain * 1e3:.2f} mm"
    )
    assert rms < 0.008
    assert worst < 0.012
    assert rms_plain < 0.05


@pytest.mark.slow
def test_unknown_payload_sag(scene: Scene) -> None:
    """2 kg at the TCP that the controller does not know: sag m g / K at 1000 N/m."""
    loaded = build_scene(robot=scene.robot.name)
    body = loaded.model.site_bodyid[loaded.tcp_site]
    add_mujoco_payload(loaded.model, body, 2.0, loaded.model.site_pos[loaded.tcp_site])
    sags = []
    for model in (
        loaded.robot.model,
        with_payload(loaded.robot.model, 2.0, [0, 0, 0], loaded.robot.tcp_frame),
    ):
        data = mujoco.MjData(loaded.model)
        loaded.reset(data)
        controller = CartesianImpedanceController(model, loaded.robot.tcp_frame)
        controller.reset(data.qpos[loaded.arm_qpos], data.qvel[loaded.arm_dof])
        trace = simulate(loaded, data, controller, 2500)
        sags.append(controller.current("position")[2] - trace.tcp[-1, 2])
    print(
        f"{scene.robot.name} unknown 2 kg payload at 1000 N/m: sag {sags[0] * 1e3:.2f} mm "
        f"(m g / K = {2.0 * 9.81:.2f} mm); payload in the model: {sags[1] * 1e3:.3f} mm"
    )
    assert sags[0] < 0.02
    assert sags[0] == pytest.approx(2.0 * 9.81 / 1000.0, rel=0.05)
    assert abs(sags[1]) < 1e-3
