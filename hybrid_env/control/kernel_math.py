"""The numerical building blocks of the compiled control kernels (numba, no library calls).

Quaternion functions that reproduce MuJoCo's ``mju_normalize3``/``4``, ``mju_mat2Quat``,
``mju_mulQuat``, ``mju_quat2Vel``, ``mju_subQuat`` and ``mju_quatIntegrate`` bit for bit (the
same operations in the same order), a cyclic Jacobi eigendecomposition of a symmetric 6 × 6
matrix (:func:`symmetric_eigen`, in place of LAPACK's ``dsyev``) and a Cholesky solve (in place
of ``dposv``). They call no library, so the kernels that inline them cache their machine code
(:mod:`hybrid_env.control.kernel_cache`, which names a cache entry by this file's content as well
as the kernel's, so a change here recompiles every kernel).

Units: quaternions (w, x, y, z); angular velocities in rad/s.
"""

from __future__ import annotations

import math

import numba
import numpy as np

MIN_VALUE = 1e-15
"""MuJoCo's ``mjMINVAL``: norms below it count as zero in the quaternion functions."""

_jit = numba.njit(cache=False, fastmath=False, error_model="numpy")


@_jit
def _normalize3(vec: np.ndarray) -> float:
    """Normalise ``vec`` (3,) in place like ``mju_normalize3`` and return its former norm."""
    norm = math.sqrt(vec[0] * vec[0] + vec[1] * vec[1] + vec[2] * vec[2])
    if norm < MIN_VALUE:
        vec[0] = 1.0
        vec[1] = 0.0
        vec[2] = 0.0
    else:
        inverse = 1.0 / norm
        vec[0] *= inverse
        vec[1] *= inverse
        vec[2] *= inverse
    return norm


@_jit
def _normalize4(quat: np.ndarray) -> None:
    """Normalise ``quat`` (4,) in place like ``mju_normalize4``."""
    norm = math.sqrt(quat[0] * quat[0] + quat[1] * quat[1] + quat[2] * quat[2] + quat[3] * quat[3])
    if norm < MIN_VALUE:
        quat[0] = 1.0
        quat[1] = 0.0
        quat[2] = 0.0
        quat[3] = 0.0
    elif abs(norm - 1.0) > MIN_VALUE:
        inverse = 1.0 / norm
        for i in range(4):
            quat[i] *= inverse


@_jit
def mul_quat(res: np.ndarray, qa: np.ndarray, qb: np.ndarray) -> None:
    """``res = qa ⊗ qb`` (``mju_mulQuat``, its order of additions; ``res`` may alias an
    input)."""
    w = (qa[0] * qb[0] - qa[1] * qb[1]) + (-qa[2] * qb[2] - qa[3] * qb[3])
    x = (qa[0] * qb[1] + qa[1] * qb[0]) + (qa[2] * qb[3] - qa[3] * qb[2])
    y = (qa[0] * qb[2] - qa[1] * qb[3]) + (qa[2] * qb[0] + qa[3] * qb[1])
    z = (qa[0] * qb[3] + qa[1] * qb[2]) + (-qa[2] * qb[1] + qa[3] * qb[0])
    res[0] = w
    res[1] = x
    res[2] = y
    res[3] = z


@_jit
def mat_to_quat(quat: np.ndarray, mat: np.ndarray) -> None:
    """The unit quaternion of the rotation matrix ``mat`` (3, 3) (``mju_mat2Quat``)."""
    if mat[0, 0] + mat[1, 1] + mat[2, 2] > 0.0:
        quat[0] = 0.5 * math.sqrt(1.0 + mat[0, 0] + mat[1, 1] + mat[2, 2])
        quat[1] = 0.25 * (mat[2, 1] - mat[1, 2]) / quat[0]
        quat[2] = 0.25 * (mat[0, 2] - mat[2, 0]) / quat[0]
        quat[3] = 0.25 * (mat[1, 0] - mat[0, 1]) / quat[0]
    elif mat[0, 0] > mat[1, 1] and mat[0, 0] > mat[2, 2]:
        quat[1] = 0.5 * math.sqrt(1.0 + mat[0, 0] - mat[1, 1] - mat[2, 2])
        quat[0] = 0.25 * (mat[2, 1] - mat[1, 2]) / quat[1]
        quat[2] = 0.25 * (mat[0, 1] + mat[1, 0]) / quat[1]
        quat[3] = 0.25 * (mat[0, 2] + mat[2, 0]) / quat[1]
    elif mat[1, 1] > mat[2, 2]:
        quat[2] = 0.5 * math.sqrt(1.0 - mat[0, 0] + mat[1, 1] - mat[2, 2])
        quat[0] = 0.25 * (mat[0, 2] - mat[2, 0]) / quat[2]
        quat[1] = 0.25 * (mat[0, 1] + mat[1, 0]) / quat[2]
        quat[3] = 0.25 * (mat[1, 2] + mat[2, 1]) / quat[2]
    else:
        quat[3] = 0.5 * math.sqrt(1.0 - mat[0, 0] - mat[1, 1] + mat[2, 2])
        quat[0] = 0.25 * (mat[1, 0] - mat[0, 1]) / quat[3]
        quat[1] = 0.25 * (mat[0, 2] + mat[2, 0]) / quat[3]
        quat[2] = 0.25 * (mat[1, 2] + mat[2, 1]) / quat[3]
    _normalize4(quat)


@_jit
def quat_to_vel(res: np.ndarray, quat: np.ndarray, dt: float) -> None:
    """The angular velocity (rad per ``dt``) that rotates by ``quat`` in ``dt``, as a rotation
    vector with ``|res| dt ≤ π`` (``mju_quat2Vel``)."""
    res[0] = quat[1]
    res[1] = quat[2]
    res[2] = quat[3]
    sin_half = _normalize3(res)
    speed = 2.0 * math.atan2(sin_half, quat[0])
    if speed > math.pi:
        speed -= 2.0 * math.pi
    speed /= dt
    res[0] *= speed
    res[1] *= speed
    res[2] *= speed


@_jit
def slerp_step(current: np.ndarray, target: np.ndarray, factor: float) -> None:
    """``current ← current ⊗ exp(α log(current⁻¹ ⊗ target))`` in place, the shortest way
    (``mju_subQuat`` then ``mju_quatIntegrate``, as :func:`hybrid_env.control.slerp_step`)."""
    inverse = np.empty(4)
    inverse[0] = current[0]
    inverse[1] = -current[1]
    inverse[2] = -current[2]
    inverse[3] = -current[3]
    difference = np.empty(4)
    mul_quat(difference, inverse, target)
    axis = np.empty(3)
    quat_to_vel(axis, difference, 1.0)
    angle = factor * _normalize3(axis)
    rotation = np.empty(4)
    if angle == 0.0:
        rotation[0] = 1.0
        rotation[1] = 0.0
        rotation[2] = 0.0
        rotation[3] = 0.0
    else:
        half = 0.5 * angle
        s = math.sin(half)
        rotation[0] = math.cos(half)
        rotation[1] = axis[0] * s
        rotation[2] = axis[1] * s
        rotation[3] = axis[2] * s
    _normalize4(current)
    mul_quat(current, current, rotation)


@_jit
def symmetric_eigen(matrix: np.ndarray, eigenvalues: np.ndarray, vectors: np.ndarray) -> None:
    """Eigenvalues and orthonormal eigenvectors (columns of ``vectors``) of the symmetric
    ``matrix`` by cyclic Jacobi rotations; ``matrix`` is overwritten (its diagonal ends as the
    eigenvalues). An off-diagonal entry is dropped once it no longer changes either diagonal
    entry it couples in floating point, so small eigenvalues keep their relative accuracy.

    ``matrix`` must be exactly symmetric: a rotation ``Gᵀ A G`` computes each entry outside
    rows and columns ``p``, ``r`` once and writes it to both triangles (the entries of applying
    ``G`` to the columns, then ``Gᵀ`` to the rows, bit for bit), then the 2 × 2 block in those
    two stages."""
    m = matrix.shape[0]
    vectors[:] = 0.0
    for i in range(m):
        vectors[i, i] = 1.0
    for _ in range(64):
        rotated = False
        for p in range(m - 1):
            for r in range(p + 1, m):
                apr = matrix[p, r]
                if apr == 0.0:
                    continue
                app = matrix[p, p]
                arr = matrix[r, r]
                negligible = 100.0 * abs(apr)
                if abs(app) + negligible == abs(app) and abs(arr) + negligible == abs(arr):
                    matrix[p, r] = 0.0
                    matrix[r, p] = 0.0
                    continue
                rotated = True
                theta = (arr - app) / (2.0 * apr)
                t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(m):
                    if k in (p, r):
                        continue
                    akp = matrix[k, p]
                    akr = matrix[k, r]
                    kp = c * akp - s * akr
                    kr = s * akp + c * akr
                    matrix[k, p] = matrix[p, k] = kp
                    matrix[k, r] = matrix[r, k] = kr
                arp = matrix[r, p]
                pp = c * app - s * apr
                pr = s * app + c * apr
                rp = c * arp - s * arr
                rr = s * arp + c * arr
                matrix[p, p] = c * pp - s * rp
                matrix[r, r] = s * pr + c * rr
                matrix[p, r] = 0.0
                matrix[r, p] = 0.0
                for k in range(m):
                    vkp = vectors[k, p]
                    vkr = vectors[k, r]
                    vectors[k, p] = c * vkp - s * vkr
                    vectors[k, r] = s * vkp + c * vkr
        if not rotated:
            break
    for i in range(m):
        eigenvalues[i] = matrix[i, i]


@_jit
def cholesky_solve(matrix: np.ndarray, rhs: np.ndarray, out: np.ndarray) -> bool:
    """Solve ``matrix · out = rhs`` for a symmetric positive-definite ``matrix`` (its upper
    triangle is read, as LAPACK's ``dposv`` with ``uplo='U'``); False if it is not positive
    definite."""
    m = matrix.shape[0]
    upper = np.zeros((m, m))
    for j in range(m):
        total = matrix[j, j]
        for k in range(j):
            total -= upper[k, j] * upper[k, j]
        if not total > 0.0:
            return False
        upper[j, j] = math.sqrt(total)
        for i in range(j + 1, m):
            total = matrix[j, i]
            for k in range(j):
                total -= upper[k, j] * upper[k, i]
            upper[j, i] = total / upper[j, j]
    for i in range(m):
        total = rhs[i]
        for k in range(i):
            total -= upper[k, i] * out[k]
        out[i] = total / upper[i, i]
    for i in range(m - 1, -1, -1):
        total = out[i]
        for k in range(i + 1, m):
            total -= upper[i, k] * out[k]
        out[i] = total / upper[i, i]
    return True
