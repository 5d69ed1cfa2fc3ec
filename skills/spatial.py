"""Spatial maths, the one home: unit quaternions (w-x-y-z), rigid poses, slerp, minimum jerk.

A unit quaternion ``q = (w, x, y, z)`` represents the rotation by the angle ``θ`` (radians)
about the unit axis ``n`` as ``q = (cos(θ/2), sin(θ/2) n)``. The DMPs use the maps::

    exp(u) = (cos|u|, sin|u| u / |u|)                      u: half-angle vector (3,)
    log(q) = sign(w) atan2(|v|, |w|) v / |v|               q = (w, v)

so that ``2 log(q)`` is the rotation vector (axis times angle) of the shortest rotation that
``q`` represents (``q`` and ``-q`` give the same vector). The product ``a ⊗ b`` applies ``b``
first, then ``a``; with the world-frame angular velocity ``ω`` (rad/s) an attitude evolves as
``q(t + h) = exp(h ω / 2) ⊗ q(t)``.

The array functions are vectorised over leading axes; the ``*_tuple`` variants handle one
quaternion as Python floats, for per-step loops where numpy's call overhead would dominate.
Poses are ``(position (3,) in m, unit quaternion (4,))`` pairs; ``pose_multiply(a, b)`` is
``b`` expressed in frame ``a`` taken to the frame ``a`` is expressed in. The minimum-jerk profile
``10 s³ − 15 s⁴ + 6 s⁵`` maps normalised time ``s`` in [0, 1] to the fraction of a rest-to-rest
motion. Matrix conversions go through :mod:`scipy.spatial.transform`.

No function validates its input: callers check shapes, finiteness and unit norm.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

FloatArray = NDArray[np.float64]

SMALL_ANGLE = 1e-12
"""Below this norm (rad) the maps use their small-angle limits."""


def _norm(v: FloatArray) -> FloatArray:
    """Euclidean norm over the last axis, keeping it (cheaper than np.linalg.norm on 4-vectors)."""
    return np.sqrt(np.einsum("...i,...i->...", v, v))[..., None]


def multiply(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Hamilton product ``a ⊗ b`` of quaternions of shape (..., 4), broadcasting."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack(
        (
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ),
        axis=-1,
    )


def conjugate(q: ArrayLike) -> FloatArray:
    """Conjugate (the inverse of a unit quaternion) of shape (..., 4)."""
    q = np.asarray(q, dtype=float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def exp(u: ArrayLike) -> FloatArray:
    """Exponential map of half-angle vectors (..., 3) to unit quaternions (..., 4)."""
    u = np.asarray(u, dtype=float)
    angle = _norm(u)
    safe = np.where(angle > SMALL_ANGLE, angle, 1.0)
    scale = np.where(angle > SMALL_ANGLE, np.sin(angle) / safe, 1.0)
    return np.concatenate((np.cos(angle), scale * u), axis=-1)


def log(q: ArrayLike) -> FloatArray:
    """Logarithm of unit quaternions (..., 4): half-angle vectors (..., 3), shortest rotation."""
    q = np.asarray(q, dtype=float)
    w = q[..., :1]
    v = q[..., 1:]
    norm = _norm(v)
    abs_w = np.abs(w)
    sign = np.where(w < 0.0, -1.0, 1.0)
    safe = np.where(norm > SMALL_ANGLE, norm, 1.0)
    scale = np.where(norm > SMALL_ANGLE, np.arctan2(norm, abs_w) / safe, 1.0 / abs_w)
    return sign * scale * v


def rotation_vector(q: ArrayLike) -> FloatArray:
    """Rotation vector (axis times angle, radians) of unit quaternions, ``2 log(q)``."""
    return 2.0 * log(q)


def from_rotation_vector(r: ArrayLike) -> FloatArray:
    """Unit quaternions (..., 4) of rotation vectors (..., 3) in radians, ``exp(r / 2)``."""
    return exp(0.5 * np.asarray(r, dtype=float))


def normalise(q: ArrayLike) -> FloatArray:
    """Scale quaternions (..., 4) to unit norm (the caller excludes zero quaternions)."""
    q = np.asarray(q, dtype=float)
    return q / _norm(q)


def make_continuous(q: ArrayLike) -> FloatArray:
    """Flip signs along axis 0 so that consecutive quaternions (N, 4) have a dot product >= 0.

    ``q`` and ``-q`` are the same rotation; a sequence that jumps hemispheres breaks finite
    differences and interpolation. The first quaternion keeps its sign.
    """
    q = np.array(q, dtype=float)
    flips = np.einsum("ij,ij->i", q[1:], q[:-1]) < 0.0
    sign = np.concatenate(([1.0], np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)))
    return q * sign[:, None]


def angle_between(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Angle (radians, in [0, π]) of the rotation between unit quaternions ``a`` and ``b``."""
    return np.linalg.norm(rotation_vector(multiply(a, conjugate(b))), axis=-1)


def rotate(q: ArrayLike, v: ArrayLike) -> FloatArray:
    """Vectors ``v`` (..., 3) rotated by unit quaternions ``q`` (..., 4), broadcasting."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def from_matrix(rotation: ArrayLike) -> FloatArray:
    """Unit quaternions (..., 4) with ``w >= 0`` of rotation matrices (..., 3, 3).

    Row-major flattened matrices (..., 9), as MuJoCo stores ``xmat``, are accepted too.
    """
    matrix = np.asarray(rotation, dtype=float)
    if matrix.shape[-1] == 9:
        matrix = matrix.reshape(*matrix.shape[:-1], 3, 3)
    quaternion = Rotation.from_matrix(matrix).as_quat(canonical=True, scalar_first=True)
    return np.asarray(quaternion, dtype=float)


def to_matrix(q: ArrayLike) -> FloatArray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4)."""
    return Rotation.from_quat(np.asarray(q, dtype=float), scalar_first=True).as_matrix()


def about_z(angle: float) -> FloatArray:
    """The unit quaternion of the rotation by ``angle`` (rad) about the z axis."""
    return np.array([math.cos(angle / 2.0), 0.0, 0.0, math.sin(angle / 2.0)])


Pose = tuple[FloatArray, FloatArray]
"""A position (3,) in m and a unit quaternion (4,) (w, x, y, z)."""


def pose_inverse(pose: Pose) -> Pose:
    """The inverse of a rigid pose."""
    inverse = conjugate(pose[1])
    return rotate(inverse, -np.asarray(pose[0], dtype=float)), inverse


def pose_multiply(a: Pose, b: Pose) -> Pose:
    """The pose ``a ∘ b`` (``b`` expressed in frame ``a``)."""
    position = np.asarray(a[0], dtype=float) + rotate(a[1], b[0])
    return position, normalise(multiply(a[1], b[1]))


def slerp(start: ArrayLike, end: ArrayLike, s: ArrayLike) -> FloatArray:
    """Quaternions (len(s), 4) on the short arc from ``start`` to ``end`` at fractions ``s``."""
    half_angle = log(multiply(end, conjugate(start)))
    return multiply(exp(np.asarray(s, dtype=float)[:, None] * half_angle), start)


def minimum_jerk(s: ArrayLike) -> FloatArray:
    """Minimum-jerk profile ``10 s³ − 15 s⁴ + 6 s⁵`` of the normalised time ``s`` in [0, 1]."""
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def minimum_jerk_rate(s: ArrayLike) -> FloatArray:
    """Derivative ``30 s² (1 − s)²`` of :func:`minimum_jerk` by ``s`` (zero outside [0, 1])."""
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    return 30.0 * s**2 * (1.0 - s) ** 2


QuaternionTuple = tuple[float, float, float, float]
VectorTuple = tuple[float, float, float]


def quaternion_tuple(q: ArrayLike) -> QuaternionTuple:
    """One quaternion (4,) as Python floats, for the ``*_tuple`` functions."""
    w, x, y, z = np.asarray(q, dtype=float).tolist()
    return w, x, y, z


def vector_tuple(v: ArrayLike) -> VectorTuple:
    """One vector (3,) as Python floats, for the ``*_tuple`` functions."""
    x, y, z = np.asarray(v, dtype=float).tolist()
    return x, y, z


def multiply_tuple(a: QuaternionTuple, b: QuaternionTuple) -> QuaternionTuple:
    """:func:`multiply` of one pair of quaternions on Python floats (per-step loops)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def conjugate_tuple(q: QuaternionTuple) -> QuaternionTuple:
    """:func:`conjugate` of one quaternion on Python floats."""
    return q[0], -q[1], -q[2], -q[3]


def rotate_tuple(q: QuaternionTuple, v: VectorTuple) -> VectorTuple:
    """:func:`rotate` of one vector by one unit quaternion on Python floats (the same
    operations in the same order: the same result to the bit)."""
    w, ux, uy, uz = q
    vx, vy, vz = v
    tx = 2.0 * (uy * vz - uz * vy)
    ty = 2.0 * (uz * vx - ux * vz)
    tz = 2.0 * (ux * vy - uy * vx)
    return (
        vx + w * tx + (uy * tz - uz * ty),
        vy + w * ty + (uz * tx - ux * tz),
        vz + w * tz + (ux * ty - uy * tx),
    )


def exp_tuple(u: VectorTuple) -> QuaternionTuple:
    """:func:`exp` of one half-angle vector on Python floats."""
    ux, uy, uz = u
    angle = math.sqrt(ux * ux + uy * uy + uz * uz)
    scale = math.sin(angle) / angle if angle > SMALL_ANGLE else 1.0
    return math.cos(angle), scale * ux, scale * uy, scale * uz


def rotation_vector_tuple(q: QuaternionTuple) -> VectorTuple:
    """:func:`rotation_vector` (``2 log(q)``, shortest rotation) of one quaternion on floats."""
    w, x, y, z = q
    norm = math.sqrt(x * x + y * y + z * z)
    scale = 2.0 * math.atan2(norm, abs(w)) / norm if norm > SMALL_ANGLE else 2.0 / abs(w)
    if w < 0.0:
        scale = -scale
    return scale * x, scale * y, scale * z
