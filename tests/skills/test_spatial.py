"""skills.spatial: quaternions, poses, slerp and minimum jerk against independent references."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from skills import spatial


def random_quaternions(n: int, seed: int = 0) -> np.ndarray:
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_multiply_and_rotate_agree_with_rotation_matrices() -> None:
    a, b = random_quaternions(50, 1), random_quaternions(50, 2)
    v = np.random.default_rng(3).normal(size=(50, 3))
    ra = Rotation.from_quat(a, scalar_first=True)
    rb = Rotation.from_quat(b, scalar_first=True)
    product = (ra * rb).as_matrix()
    np.testing.assert_allclose(spatial.to_matrix(spatial.multiply(a, b)), product, atol=1e-14)
    np.testing.assert_allclose(spatial.rotate(a, v), ra.apply(v), atol=1e-14)


def test_from_matrix_takes_square_and_mujoco_flat_matrices() -> None:
    for q in random_quaternions(20, 4):
        flat = np.empty(9)
        mujoco.mju_quat2Mat(flat, q)
        expected = q if q[0] >= 0 else -q
        np.testing.assert_allclose(spatial.from_matrix(flat), expected, atol=1e-14)
        np.testing.assert_allclose(spatial.from_matrix(flat.reshape(3, 3)), expected, atol=1e-14)


def test_pose_inverse_and_multiply_compose_to_identity() -> None:
    rng = np.random.default_rng(5)
    pose = (rng.normal(size=3), random_quaternions(1, 6)[0])
    position, quaternion = spatial.pose_multiply(pose, spatial.pose_inverse(pose))
    np.testing.assert_allclose(position, 0.0, atol=1e-15)
    assert spatial.angle_between(quaternion, [1.0, 0.0, 0.0, 0.0]) < 1e-14
    point = rng.normal(size=3)
    moved, _ = spatial.pose_multiply(pose, (point, np.array([1.0, 0.0, 0.0, 0.0])))
    np.testing.assert_allclose(moved, pose[0] + spatial.rotate(pose[1], point), atol=1e-15)


def test_rotation_vector_round_trip_and_angle_near_zero() -> None:
    r = np.random.default_rng(7).uniform(-3.0, 3.0, size=(100, 3))
    r = r[np.linalg.norm(r, axis=1) < np.pi]
    np.testing.assert_allclose(
        spatial.rotation_vector(spatial.from_rotation_vector(r)), r, atol=1e-12
    )
    tiny = spatial.from_rotation_vector([1e-9, 0.0, 0.0])
    assert spatial.angle_between(tiny, [1.0, 0.0, 0.0, 0.0]) == pytest.approx(1e-9, rel=1e-6)


def test_slerp_follows_the_short_arc_at_constant_rate() -> None:
    start = spatial.about_z(0.2)
    end = -spatial.about_z(1.4)  # the antipode: slerp still turns by 1.2 rad
    s = np.linspace(0.0, 1.0, 7)
    path = spatial.slerp(start, end, s)
    angles = spatial.angle_between(path, start)
    np.testing.assert_allclose(angles, 1.2 * s, atol=1e-12)


def test_minimum_jerk_profile_and_rate() -> None:
    s = np.linspace(0.0, 1.0, 1001)
    profile = spatial.minimum_jerk(s)
    assert profile[0] == 0.0 and profile[-1] == 1.0 and profile[500] == pytest.approx(0.5)
    np.testing.assert_allclose(np.gradient(profile, s), spatial.minimum_jerk_rate(s), atol=1e-5)
    assert spatial.minimum_jerk_rate(0.5) == pytest.approx(1.875)
    assert spatial.minimum_jerk(-0.5) == 0.0 and spatial.minimum_jerk(1.5) == 1.0


def test_float_tuple_functions_give_the_array_functions_numbers() -> None:
    """The per-step tuple variants: the product, conjugate and rotation to the bit (the same
    operations in the same order), the logarithm and exponential maps to rounding."""
    rng = np.random.default_rng(11)
    for _ in range(2000):
        a, b = (q / np.linalg.norm(q) for q in rng.normal(size=(2, 4)))
        v = rng.normal(size=3) * 10.0 ** rng.uniform(-4, 1)
        qa, qb = spatial.quaternion_tuple(a), spatial.quaternion_tuple(b)
        np.testing.assert_array_equal(spatial.multiply_tuple(qa, qb), spatial.multiply(a, b))
        np.testing.assert_array_equal(spatial.conjugate_tuple(qa), spatial.conjugate(a))
        rotated = spatial.rotate_tuple(qa, spatial.vector_tuple(v))
        np.testing.assert_array_equal(rotated, spatial.rotate(a, v))
        np.testing.assert_allclose(
            spatial.rotation_vector_tuple(qa), spatial.rotation_vector(a), rtol=0, atol=1e-14
        )
        np.testing.assert_allclose(
            spatial.exp_tuple(spatial.vector_tuple(v)), spatial.exp(v), rtol=0, atol=1e-14
        )
