"""The Cartesian impedance control law as one compiled (numba) kernel per control cycle.

:func:`cartesian_cycle` does everything :class:`~hybrid_env.control.CartesianImpedanceController`
computes in a cycle after its model's calls (Pinocchio's bias forces, inverse mass matrix, frame
placement and Jacobian): the gain and target filters and the reference slerp
(:mod:`hybrid_env.control.filters`), the gain-derived damping quantities
(:mod:`hybrid_env.control.cartesian_targets`), the pose error, the wrench limit, both damping
designs (:mod:`hybrid_env.control.damping`), both nullspace projectors, and the torque-rate
limit and saturation of :class:`~hybrid_env.control.filters.TorqueLimiter`. The formulas are
those of :mod:`hybrid_env.control.impedance`; the quaternion functions reproduce MuJoCo's
``mju_mat2Quat``, ``mju_mulQuat``, ``mju_quat2Vel``, ``mju_subQuat`` and ``mju_quatIntegrate``;
the 6 × 6 symmetric eigendecomposition (cyclic Jacobi, :func:`symmetric_eigen`) and the
Cholesky solve replace LAPACK's ``dsyev`` and ``dposv``, so the kernel calls no library and its
machine code caches (:mod:`hybrid_env.control.kernel_cache`).

The kernel works in place on the controller's own arrays (filter values, derived gains, the
limiter's last torque), so the controller's Python side sees every update. It returns a status
word of the ``STATUS_*`` bits.

Frames and units: world axes; m, rad, N, N·m, m/s, rad/s; quaternions (w, x, y, z).
"""

from __future__ import annotations

import functools
import math

import numba
import numpy as np

from hybrid_env.control.kernel_cache import compile_kernel

MIN_VALUE = 1e-15
"""MuJoCo's ``mjMINVAL``: norms below it count as zero in the quaternion functions."""

STATUS_GAINS_SETTLED = 1
"""The gains reached their targets this cycle (they are set to them and stop moving)."""
STATUS_QUAT_SETTLED = 2
"""The reference orientation reached its target this cycle."""
STATUS_PROJECTION_FAILED = 4
"""The nullspace projection's matrix was not positive definite (no torque was written)."""
STATUS_DAMPING_FAILED = 8
"""The inverse task inertia was not finite (no torque was written)."""

DAMPING_INERTIA = 0
DAMPING_UNIT = 1
PROJECTOR_DYNAMIC = 0
PROJECTOR_KINEMATIC = 1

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
def _filter_step(value: np.ndarray, target: np.ndarray, factor: np.ndarray) -> None:
    """One cycle of the first-order filters ``x ← x + α (x* − x)``."""
    for i in range(value.shape[0]):
        value[i] += (target[i] - value[i]) * factor[i]


@_jit
def _converged(value: np.ndarray, target: np.ndarray) -> bool:
    """:meth:`hybrid_env.control.FirstOrderFilter.converged` at its default tolerance."""
    largest_gap = 0.0
    largest_target = 0.0
    for i in range(value.shape[0]):
        largest_gap = max(largest_gap, abs(target[i] - value[i]))
        largest_target = max(largest_target, abs(target[i]))
    return largest_gap <= 1e-9 * (1.0 + largest_target)


@_jit
def _derived_gains(
    gains: np.ndarray,
    n: int,
    outer: np.ndarray,
    scale: np.ndarray,
    unit_damping: np.ndarray,
    ns_damping: np.ndarray,
) -> None:
    """The quantities of the damping that depend on the gains only: ``√K √Kᵀ``,
    ``√(2ζK)``, ``2ζ√K`` and ``2ζ_ns √K_ns`` (gains laid out as K, ζ, K_ns, ζ_ns)."""
    for i in range(6):
        root_i = math.sqrt(gains[i])
        for j in range(6):
            outer[i, j] = root_i * math.sqrt(gains[j])
        scale[i] = math.sqrt(2.0 * gains[6 + i] * gains[i])
        unit_damping[i] = 2.0 * gains[6 + i] * root_i
    for i in range(n):
        ns_damping[i] = 2.0 * gains[12 + n + i] * math.sqrt(gains[12 + i])


@_jit
def symmetric_eigen(matrix: np.ndarray, eigenvalues: np.ndarray, vectors: np.ndarray) -> None:
    """Eigenvalues and orthonormal eigenvectors (columns of ``vectors``) of the symmetric
    ``matrix`` by cyclic Jacobi rotations; ``matrix`` is overwritten (its diagonal ends as the
    eigenvalues). An off-diagonal entry is dropped once it no longer changes either diagonal
    entry it couples in floating point, so small eigenvalues keep their relative accuracy."""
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
                    akp = matrix[k, p]
                    akr = matrix[k, r]
                    matrix[k, p] = c * akp - s * akr
                    matrix[k, r] = s * akp + c * akr
                for k in range(m):
                    apk = matrix[p, k]
                    ark = matrix[r, k]
                    matrix[p, k] = c * apk - s * ark
                    matrix[r, k] = s * apk + c * ark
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
def _cholesky_solve(matrix: np.ndarray, rhs: np.ndarray, out: np.ndarray) -> bool:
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


def cartesian_cycle(
    q: np.ndarray,
    qd: np.ndarray,
    bias: np.ndarray,
    minv: np.ndarray,
    jac: np.ndarray,
    translation: np.ndarray,
    rotation: np.ndarray,
    gains: np.ndarray,
    gains_target: np.ndarray,
    gains_factor: np.ndarray,
    targets: np.ndarray,
    targets_target: np.ndarray,
    targets_factor: np.ndarray,
    quat: np.ndarray,
    quat_target: np.ndarray,
    derived: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    max_wrench: np.ndarray,
    limiter: tuple[np.ndarray, np.ndarray, np.ndarray],
    error: np.ndarray,
    tau: np.ndarray,
    options: tuple[bool, bool, bool, int, int, float, float],
) -> int:
    """One control cycle of the Cartesian impedance law, in place (see the module docs).

    Args:
        q: joint positions (rad), (n,).
        qd: joint velocities (rad/s), (n,).
        bias: ``C(q, q̇) q̇ + g(q)`` of the controller's model (N·m), (n,).
        minv: ``M(q)⁻¹`` (n, n), read only for the inertia design or the dynamic projector.
        jac: the frame Jacobian (6, n), linear rows then angular, world axes.
        translation: the frame's world position (m), (3,).
        rotation: the frame's world rotation matrix (3, 3).
        gains: the filtered gains K (6), ζ (6), K_ns (n), ζ_ns (n), updated while moving.
        gains_target: their targets.
        gains_factor: their per-cycle filter factors.
        targets: the filtered q_ns (n, rad), wrench (6, N and N·m), position (3, m) and twist
            (6, m/s and rad/s), updated.
        targets_target: their targets.
        targets_factor: their per-cycle filter factors.
        quat: the filtered reference orientation (w, x, y, z), updated while moving.
        quat_target: its target.
        derived: ``√K√Kᵀ`` (6, 6), ``√(2ζK)`` (6), ``2ζ√K`` (6), ``2ζ_ns√K_ns`` (n), updated
            while the gains move.
        max_wrench: the limit on ``K e + F_cmd`` per axis (N, N·m; ``inf`` for none), (6,).
        limiter: the last commanded torque (N·m, updated), the torque limits (N·m) and the
            rate limits (N·m per cycle, ``inf`` for none), each (n,).
        error: the pose error ``e`` (m, then rad), (6,), written.
        tau: the torque to command (N·m), (n,), written.
        options: whether the gains move, whether the reference orientation moves, whether
            the wrench is limited, the damping design
            (:data:`DAMPING_INERTIA` or :data:`DAMPING_UNIT`), the projector
            (:data:`PROJECTOR_DYNAMIC` or :data:`PROJECTOR_KINEMATIC`), the reference's filter
            factor and the regularisation.

    Returns:
        The ``STATUS_*`` bits of this cycle.
    """
    gains_moving, quat_moving, limit_wrench, damping, projector, reference, regular = options
    outer, scale, unit_damping, ns_damping = derived
    last, torque_limit, rate_limit = limiter
    n = q.shape[0]
    status = 0

    if gains_moving:
        _filter_step(gains, gains_target, gains_factor)
        if _converged(gains, gains_target):
            gains[:] = gains_target
            status |= STATUS_GAINS_SETTLED
        _derived_gains(gains, n, outer, scale, unit_damping, ns_damping)
    _filter_step(targets, targets_target, targets_factor)
    if quat_moving:
        slerp_step(quat, quat_target, reference)
        dot = quat[0] * quat_target[0]
        for i in range(1, 4):
            dot += quat[i] * quat_target[i]
        if abs(dot) > 1.0 - 1e-14:
            quat[:] = quat_target
            status |= STATUS_QUAT_SETTLED

    q_ns = targets[:n]
    wrench = targets[n : n + 6]
    position = targets[n + 6 : n + 9]
    twist = targets[n + 9 : n + 15]

    for i in range(3):
        error[i] = position[i] - translation[i]
    current = np.empty(4)
    mat_to_quat(current, rotation)
    current[1] = -current[1]
    current[2] = -current[2]
    current[3] = -current[3]
    error_quat = np.empty(4)
    mul_quat(error_quat, quat, current)
    if error_quat[0] < 0.0:
        for i in range(4):
            error_quat[i] = -error_quat[i]
    quat_to_vel(error[3:], error_quat, 1.0)

    force = np.empty(6)
    velocity_error = np.empty(6)
    for i in range(6):
        force[i] = gains[i] * error[i] + wrench[i]
        if limit_wrench:
            force[i] = max(min(force[i], max_wrench[i]), -max_wrench[i])
        velocity = 0.0
        for j in range(n):
            velocity += jac[i, j] * qd[j]
        velocity_error[i] = twist[i] - velocity

    dynamic = damping == DAMPING_INERTIA or projector == PROJECTOR_DYNAMIC
    jm = np.zeros((6, n))
    inverse_inertia = np.zeros((6, 6))
    if dynamic:
        for i in range(6):
            for k in range(n):
                total = 0.0
                for j in range(n):
                    total += jac[i, j] * minv[j, k]
                jm[i, k] = total
        for i in range(6):
            for j in range(6):
                total = 0.0
                for k in range(n):
                    total += jm[i, k] * jac[j, k]
                inverse_inertia[i, j] = total

    ns_gain = np.empty(n)
    if damping == DAMPING_INERTIA:
        weighted = np.empty((6, 6))
        for i in range(6):
            for j in range(6):
                if not math.isfinite(inverse_inertia[i, j]):
                    return status | STATUS_DAMPING_FAILED
                # the upper triangle, as the reference's LAPACK dsyev reads it
                a, b = (i, j) if i <= j else (j, i)
                weighted[i, j] = inverse_inertia[a, b] * outer[a, b]
        eigenvalues = np.empty(6)
        vectors = np.empty((6, 6))
        symmetric_eigen(weighted, eigenvalues, vectors)
        scaled = scale * velocity_error
        for m in range(6):
            modal = 0.0
            for i in range(6):
                modal += vectors[i, m] * scaled[i]
            modal /= math.sqrt(eigenvalues[m] + regular)
            for i in range(6):
                force[i] += scale[i] * vectors[i, m] * modal
        for i in range(n):
            ns_gain[i] = ns_damping[i] / math.sqrt(minv[i, i])
    else:
        for i in range(6):
            force[i] += unit_damping[i] * velocity_error[i]
        for i in range(n):
            ns_gain[i] = ns_damping[i]

    ns = np.empty(n)
    for i in range(n):
        ns[i] = (q_ns[i] - q[i]) * gains[12 + i] - ns_gain[i] * qd[i]
    system = np.empty((6, 6))
    rhs = np.empty(6)
    if projector == PROJECTOR_DYNAMIC:
        for i in range(6):
            for j in range(6):
                system[i, j] = inverse_inertia[i, j]
            system[i, i] += regular
            total = 0.0
            for k in range(n):
                total += jm[i, k] * ns[k]
            rhs[i] = total
    else:
        for i in range(6):
            for j in range(6):
                total = 0.0
                for k in range(n):
                    total += jac[i, k] * jac[j, k]
                system[i, j] = total
            system[i, i] += regular
            total = 0.0
            for k in range(n):
                total += jac[i, k] * ns[k]
            rhs[i] = total
    z = np.empty(6)
    if not _cholesky_solve(system, rhs, z):
        return status | STATUS_PROJECTION_FAILED
    for i in range(6):
        force[i] -= z[i]

    for j in range(n):
        total = bias[j] + ns[j]
        for i in range(6):
            total += jac[i, j] * force[i]
        step = min(max(total - last[j], -rate_limit[j]), rate_limit[j])
        value = last[j] + step
        value = min(max(value, -torque_limit[j]), torque_limit[j])
        last[j] = value
        tau[j] = value
    return status


_VECTOR = "float64[::1]"
_MATRIX = "float64[:, :]"
SIGNATURE = (
    f"int64({_VECTOR}, {_VECTOR}, {_VECTOR}, {_MATRIX}, {_MATRIX}, {_VECTOR}, {_MATRIX}, "
    + ", ".join([_VECTOR] * 8)
    + f", Tuple(({_MATRIX}, {_VECTOR}, {_VECTOR}, {_VECTOR})), {_VECTOR}, "
    f"UniTuple({_VECTOR}, 3), {_VECTOR}, {_VECTOR}, "
    "Tuple((boolean, boolean, boolean, int64, int64, float64, float64)))"
)
"""The kernel's one signature: C-contiguous vectors, matrices of any layout."""


@functools.cache
def cartesian_kernel() -> numba.core.registry.CPUDispatcher:
    """The compiled :func:`cartesian_cycle`, loaded from the kernel cache or compiled once
    (:func:`hybrid_env.control.kernel_cache.compile_kernel`)."""
    return compile_kernel(cartesian_cycle, SIGNATURE)
