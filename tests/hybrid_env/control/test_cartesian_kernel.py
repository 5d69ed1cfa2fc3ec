"""The compiled Cartesian (and joint) impedance kernels against the numpy reference
implementations.

Both implementations run side by side on the same states, references and gains (random, over
both damping designs, both projectors, both robots, with moving gain and reference filters, the
wrench limit and the torque-rate limit switched on and off) and must command the same torques
to 1e-9 N·m (absolute, or relative to the torque's size), keep the same filtered targets and
report the same pose error. The kernel's quaternion functions are checked against MuJoCo's and
its eigendecomposition against LAPACK's, as Python functions (the compiled kernel is checked as
a whole above; compiling each helper on its own would cost seconds per test run).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from hybrid_env.control import (
    CartesianImpedanceController,
    ControlError,
    FilterFactors,
    JointImpedanceController,
    kernel_math,
)
from hybrid_env.scene import HOME_Q, Scene, build_scene

mat_to_quat = kernel_math.mat_to_quat.py_func
quat_to_vel = kernel_math.quat_to_vel.py_func
symmetric_eigen = kernel_math.symmetric_eigen.py_func

TOLERANCE = 1e-9
"""N·m, absolute or relative to the torque's magnitude (whichever is larger)."""
TARGET_NAMES = (
    "stiffness",
    "damping_ratio",
    "nullspace_stiffness",
    "nullspace_damping_ratio",
    "nullspace_configuration",
    "wrench",
    "position",
    "twist",
    "quaternion",
)


@pytest.fixture(scope="module", params=["iiwa14", "iiwa7"])
def scene(request: pytest.FixtureRequest) -> Scene:
    return build_scene(robot=request.param)


def random_options(rng: np.random.Generator) -> dict[str, object]:
    """Controller arguments drawn over their whole ranges (zero gains included)."""
    stiffness = rng.uniform(0.0, [5000.0] * 3 + [300.0] * 3)
    stiffness[rng.random(6) < 0.1] = 0.0
    return {
        "stiffness": stiffness,
        "damping_ratio": rng.uniform(0.0, 2.0, 6),
        "nullspace_stiffness": rng.uniform(0.0, 50.0, 7),
        "nullspace_damping_ratio": rng.uniform(0.0, 2.0, 7),
        "delta_tau_max": math.inf if rng.random() < 0.5 else rng.uniform(0.2, 2.0),
        "max_wrench": math.inf if rng.random() < 0.5 else rng.uniform(5.0, 50.0, 6),
        "filters": FilterFactors(
            reference=rng.uniform(0.01, 1.0),
            gains=rng.uniform(0.001, 1.0),
            nullspace=rng.uniform(0.001, 1.0),
            wrench=rng.uniform(0.01, 1.0),
        ),
    }


def assert_same_torque(reference: np.ndarray, compiled: np.ndarray) -> None:
    gap = np.abs(reference - compiled) / np.maximum(1.0, np.abs(reference))
    assert gap.max() <= TOLERANCE, f"largest gap {gap.max():.3g} at {reference} vs {compiled}"


@pytest.mark.parametrize("damping", ["inertia", "unit"])
@pytest.mark.parametrize("projector", ["dynamic", "kinematic"])
def test_compiled_law_matches_numpy_law(scene: Scene, damping: str, projector: str) -> None:
    rng = np.random.default_rng([len(scene.robot.name), len(damping), len(projector)])
    model, frame = scene.robot.model, scene.robot.tcp_frame
    steps = 0
    for _ in range(4):
        options = random_options(rng)
        pair = [
            CartesianImpedanceController(
                model,
                frame,
                damping=damping,
                nullspace_projector=projector,
                implementation=implementation,
                **options,
            )
            for implementation in ("numpy", "compiled")
        ]
        q0 = HOME_Q + rng.uniform(-0.4, 0.4, 7)
        qd0 = rng.uniform(-0.3, 0.3, 7)
        for controller in pair:
            controller.reset(q0, qd0)
        position = pair[0].current("position") + rng.uniform(-0.1, 0.1, 3)
        quat, twist = rng.normal(size=4), rng.uniform(-0.3, 0.3, 6)
        stiffness = random_options(rng)["stiffness"]
        wrench, q_ns = rng.uniform(-10.0, 10.0, 6), q0 + rng.uniform(-0.2, 0.2, 7)
        for cycle in range(60):
            if cycle in (0, 30):
                ratio = rng.uniform(0.0, 2.0, 6) if cycle else 1.0
                for controller in pair:
                    controller.set_reference(position, quat, twist)
                    controller.set_stiffness(stiffness)
                    controller.set_damping_ratio(ratio)
                    controller.set_wrench(wrench)
                    controller.set_nullspace(configuration=q_ns, stiffness=5.0 + cycle)
            q = q0 + rng.uniform(-0.05, 0.05, 7)
            qd = rng.uniform(-1.0, 1.0, 7)
            assert_same_torque(pair[0].compute(q, qd), pair[1].compute(q, qd))
            np.testing.assert_allclose(pair[1].error, pair[0].error, rtol=0.0, atol=1e-12)
            steps += 1
        for name in TARGET_NAMES:
            np.testing.assert_allclose(pair[1].current(name), pair[0].current(name), atol=1e-12)
        assert_same_torque(pair[0].last_torque, pair[1].last_torque)
    assert steps == 240


def test_settling_flags_agree_with_numpy() -> None:
    """Gains and reference orientation settle at the same cycle in both implementations, after
    which the filtered values equal their targets exactly."""
    scene = build_scene(robot="iiwa14")
    filters = FilterFactors(reference=0.5, gains=0.5)
    pair = [
        CartesianImpedanceController(
            scene.robot.model, scene.robot.tcp_frame, filters=filters, implementation=name
        )
        for name in ("numpy", "compiled")
    ]
    for controller in pair:
        controller.reset(HOME_Q)
        position, quat = controller.current("position"), controller.current("quaternion")
        controller.set_reference(position, [quat[1], -quat[0], quat[3], -quat[2]])
        controller.set_stiffness([900.0, 800.0, 700.0, 90.0, 80.0, 70.0])
    for _ in range(80):
        assert_same_torque(
            pair[0].compute(HOME_Q, np.zeros(7)), pair[1].compute(HOME_Q, np.zeros(7))
        )
    for controller in pair:
        np.testing.assert_array_equal(
            controller.current("stiffness"), controller.target("stiffness")
        )
        np.testing.assert_array_equal(
            controller.current("quaternion"), controller.target("quaternion")
        )


@pytest.mark.parametrize("damping", ["inertia", "unit"])
def test_non_finite_state_raises_control_error(damping: str) -> None:
    scene = build_scene(robot="iiwa7")
    controller = CartesianImpedanceController(
        scene.robot.model, scene.robot.tcp_frame, damping=damping
    )
    controller.reset(HOME_Q)
    q = HOME_Q.copy()
    q[2] = math.nan
    with pytest.raises(ControlError, match=r"(damping design|nullspace projection) failed"):
        controller.compute(q, np.zeros(7))


def test_quaternion_functions_match_mujoco() -> None:
    rng = np.random.default_rng(7)
    for _ in range(200):
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        matrix = np.empty(9)
        mujoco.mju_quat2Mat(matrix, quat)
        expected, got = np.empty(4), np.empty(4)
        mujoco.mju_mat2Quat(expected, matrix)
        mat_to_quat(got, matrix.reshape(3, 3))
        np.testing.assert_allclose(got, expected, atol=1e-14)

        expected_vel, got_vel = np.empty(3), np.empty(3)
        mujoco.mju_quat2Vel(expected_vel, quat, 0.5)
        quat_to_vel(got_vel, quat, 0.5)
        np.testing.assert_allclose(got_vel, expected_vel, atol=1e-13)

        target = rng.normal(size=4)
        target /= np.linalg.norm(target)
        factor = rng.uniform(0.01, 1.0)
        expected, got, scratch = quat.copy(), quat.copy(), np.empty(3)
        mujoco.mju_subQuat(scratch, target, expected)
        mujoco.mju_quatIntegrate(expected, scratch, factor)
        kernel_math.slerp_step.py_func(got, target, factor)
        np.testing.assert_allclose(got, expected, atol=1e-14)


def test_symmetric_eigen_matches_lapack_including_zero_rows() -> None:
    rng = np.random.default_rng(11)
    for trial in range(50):
        root = rng.normal(size=(6, 6))
        product = root @ root.T * rng.uniform(1e-3, 1e4)
        matrix = np.triu(product) + np.triu(product, 1).T  # exactly symmetric, as the law's
        if trial % 5 == 0:
            matrix[trial % 6, :] = 0.0
            matrix[:, trial % 6] = 0.0
        values, vectors = np.empty(6), np.empty((6, 6))
        symmetric_eigen(matrix.copy(), values, vectors)
        scale = np.abs(matrix).max()
        np.testing.assert_allclose(np.sort(values), np.linalg.eigvalsh(matrix), atol=1e-13 * scale)
        np.testing.assert_allclose(vectors.T @ vectors, np.eye(6), atol=1e-13)
        np.testing.assert_allclose(
            vectors @ np.diag(values) @ vectors.T, matrix, atol=1e-12 * scale
        )


@pytest.mark.parametrize("damping", ["inertia", "unit"])
def test_compiled_joint_law_matches_numpy_law(scene: Scene, damping: str) -> None:
    rng = np.random.default_rng([len(scene.robot.name), len(damping)])
    for _ in range(4):
        options = {
            "stiffness": rng.uniform(0.0, 500.0, 7),
            "damping_ratio": rng.uniform(0.0, 2.0, 7),
            "delta_tau_max": math.inf if rng.random() < 0.5 else rng.uniform(0.2, 2.0),
            "filters": FilterFactors(
                reference=rng.uniform(0.01, 1.0), gains=rng.uniform(0.01, 1.0)
            ),
        }
        pair = [
            JointImpedanceController(
                scene.robot.model, damping=damping, implementation=name, **options
            )
            for name in ("numpy", "compiled")
        ]
        q0 = HOME_Q + rng.uniform(-0.4, 0.4, 7)
        reference, velocity = q0 + rng.uniform(-0.2, 0.2, 7), rng.uniform(-0.5, 0.5, 7)
        stiffness = rng.uniform(0.0, 800.0, 7)
        for controller in pair:
            controller.reset(q0)
            controller.set_reference(reference, velocity)
            controller.set_stiffness(stiffness)
        for _ in range(40):
            q, qd = q0 + rng.uniform(-0.05, 0.05, 7), rng.uniform(-1.0, 1.0, 7)
            assert_same_torque(pair[0].compute(q, qd), pair[1].compute(q, qd))
        for name in ("stiffness", "damping_ratio", "position", "velocity"):
            np.testing.assert_array_equal(pair[1].current(name), pair[0].current(name))


def test_minverse_leaves_the_placements_and_jacobians_of_computejointjacobians(
    scene: Scene,
) -> None:
    """The compiled controller reads the TCP placement and Jacobian after
    ``pin.computeMinverse`` without ``pin.computeJointJacobians`` (dynamic designs): at random
    states they are those of ``computeJointJacobians``, bit for bit."""
    model, frame = scene.robot.model, scene.robot.tcp_frame
    minverse, jacobians = model.createData(), model.createData()
    rng = np.random.default_rng(3)
    for _ in range(200):
        q = rng.uniform(-2.9, 2.9, 7)
        pin.computeMinverse(model, minverse, q)
        pin.computeJointJacobians(model, jacobians, q)
        placements = [pin.updateFramePlacement(model, d, frame) for d in (minverse, jacobians)]
        assert np.array_equal(placements[0].translation, placements[1].translation)
        assert np.array_equal(placements[0].rotation, placements[1].rotation)
        assert np.array_equal(
            pin.getFrameJacobian(model, minverse, frame, pin.LOCAL_WORLD_ALIGNED),
            pin.getFrameJacobian(model, jacobians, frame, pin.LOCAL_WORLD_ALIGNED),
        )
