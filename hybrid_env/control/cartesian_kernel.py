"""The Cartesian impedance control law as one compiled (numba) kernel per control cycle.

:func:`cartesian_cycle` does everything :class:`~hybrid_env.control.CartesianImpedanceController`
computes in a cycle: the model's terms (bias forces, inverse mass matrix, TCP pose and Jacobian,
by the rigid-body functions of :mod:`hybrid_env.control.rigid_body` on the arrays of
:func:`hybrid_env.control.arm_dynamics.chain_arrays`, in place of Pinocchio's calls), the gain
and target filters and the reference slerp
(:mod:`hybrid_env.control.filters`), the gain-derived damping quantities
(:mod:`hybrid_env.control.cartesian_targets`), the pose error, the wrench limit, both damping
designs (:mod:`hybrid_env.control.damping`), both nullspace projectors, and the torque-rate
limit and saturation of :class:`~hybrid_env.control.filters.TorqueLimiter`. The formulas are
those of :mod:`hybrid_env.control.impedance`; the quaternion functions reproduce MuJoCo's
``mju_mat2Quat``, ``mju_mulQuat``, ``mju_quat2Vel``, ``mju_subQuat`` and ``mju_quatIntegrate``;
the 6 × 6 symmetric eigendecomposition (cyclic Jacobi) and the Cholesky solve of
:mod:`hybrid_env.control.kernel_math` replace LAPACK's ``dsyev`` and ``dposv``, so the
kernel calls no library and its machine code caches (:mod:`hybrid_env.control.kernel_cache`).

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

from hybrid_env.control.errors import ControlError
from hybrid_env.control.kernel_cache import compile_kernel
from hybrid_env.control.kernel_math import (
    cholesky_solve,
    mat_to_quat,
    mul_quat,
    quat_to_vel,
    slerp_step,
    symmetric_eigen,
)
from hybrid_env.control.rigid_body import cholesky_inverse, model_terms

STATUS_GAINS_SETTLED = 1
"""The gains reached their targets this cycle (they are set to them and stop moving)."""
STATUS_QUAT_SETTLED = 2
"""The reference orientation reached its target this cycle."""
STATUS_PROJECTION_FAILED = 4
"""The nullspace projection's matrix was not positive definite (no torque was written)."""
STATUS_DAMPING_FAILED = 8
"""The inverse task inertia was not finite (no torque was written)."""
STATUS_MASS_FAILED = 16
"""The model's mass matrix was not positive definite (no torque was written)."""

DAMPING_INERTIA = 0
DAMPING_UNIT = 1
PROJECTOR_DYNAMIC = 0
PROJECTOR_KINEMATIC = 1

_jit = numba.njit(cache=False, fastmath=False, error_model="numpy")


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


def cartesian_cycle(
    q: np.ndarray,
    qd: np.ndarray,
    links: np.ndarray,
    frame: np.ndarray,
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
    """One control cycle of the Cartesian impedance law, in place (see the module docs): the
    model's terms at ``q``, ``qd`` (:func:`~hybrid_env.control.rigid_body.model_terms` on the
    chain ``links`` and ``frame`` of :mod:`hybrid_env.control.rigid_body`), then
    :func:`cartesian_law` with the other arguments (documented there).

    Returns:
        The ``STATUS_*`` bits of this cycle.
    """
    n = q.shape[0]
    dynamic = options[3] == DAMPING_INERTIA or options[4] == PROJECTOR_DYNAMIC
    terms = (np.empty(3), np.empty((3, 3)), np.empty((6, n)), np.empty(n), np.empty((n, n)))
    scratch = (np.empty((n, 6)), np.empty((n, 13)))
    model_terms(q, qd, links, frame, dynamic, scratch, terms, np.empty(n))
    return cartesian_law(
        q,
        qd,
        terms,
        (gains, gains_target, gains_factor),
        (targets, targets_target, targets_factor),
        (quat, quat_target),
        derived,
        max_wrench,
        limiter,
        error,
        tau,
        options,
    )


@_jit
def cartesian_law(
    q: np.ndarray,
    qd: np.ndarray,
    terms: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    gain_filter: tuple[np.ndarray, np.ndarray, np.ndarray],
    target_filter: tuple[np.ndarray, np.ndarray, np.ndarray],
    orientation: tuple[np.ndarray, np.ndarray],
    derived: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    max_wrench: np.ndarray,
    limiter: tuple[np.ndarray, np.ndarray, np.ndarray],
    error: np.ndarray,
    tau: np.ndarray,
    options: tuple[bool, bool, bool, int, int, float, float],
) -> int:
    """The law of one control cycle given the model's terms at the state, in place.

    Args:
        q: joint positions (rad), (n,).
        qd: joint velocities (rad/s), (n,).
        terms: at ``q``, ``qd``: the TCP's world position (m), rotation matrix, Jacobian (6, n,
            ``LOCAL_WORLD_ALIGNED``), ``C(q, q̇) q̇ + g(q)`` (N·m) and ``M(q)`` (read only where
            the design or the projector is dynamic), as
            :func:`~hybrid_env.control.rigid_body.model_terms` writes them.
        gain_filter: the filtered gains K (6), ζ (6), K_ns (n), ζ_ns (n), updated while moving;
            their targets; their per-cycle filter factors.
        target_filter: the filtered q_ns (n, rad), wrench (6, N and N·m), position (3, m) and
            twist (6, m/s and rad/s), updated; their targets; their per-cycle filter factors.
        orientation: the filtered reference orientation (w, x, y, z), updated while moving, and
            its target.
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
    translation, rotation, jac, bias, mass = terms
    gains, gains_target, gains_factor = gain_filter
    targets, targets_target, targets_factor = target_filter
    quat, quat_target = orientation
    outer, scale, unit_damping, ns_damping = derived
    last, torque_limit, rate_limit = limiter
    n = q.shape[0]
    status = 0

    dynamic = damping == DAMPING_INERTIA or projector == PROJECTOR_DYNAMIC
    minv = np.empty((n, n))
    if dynamic and not cholesky_inverse(mass, minv):
        return STATUS_MASS_FAILED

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
    if not cholesky_solve(system, rhs, z):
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


def check_status(status: int, q: np.ndarray, qd: np.ndarray) -> None:
    """Raise the error a kernel's status word reports for the state ``q`` (rad), ``qd``
    (rad/s).

    Raises:
        ControlError: :data:`STATUS_MASS_FAILED` (the model's mass matrix is not positive
            definite), :data:`STATUS_DAMPING_FAILED` (the task-space inertia is not finite) or
            :data:`STATUS_PROJECTION_FAILED` (the nullspace projection's matrix is not positive
            definite).
    """
    if status & STATUS_MASS_FAILED:
        raise ControlError(f"the model's mass matrix is not positive definite at q = {q.tolist()}")
    if status & STATUS_DAMPING_FAILED:
        raise ControlError(
            f"the damping design failed: the task-space inertia is not finite at "
            f"q = {q.tolist()}, qd = {qd.tolist()}"
        )
    if status & STATUS_PROJECTION_FAILED:
        raise ControlError(
            "the nullspace projection failed (its matrix is not positive definite) at "
            f"q = {q.tolist()}"
        )


_VECTOR = "float64[::1]"
_MATRIX = "float64[:, :]"
SIGNATURE = (
    f"int64({_VECTOR}, {_VECTOR}, float64[:, ::1], {_VECTOR}, "
    + ", ".join([_VECTOR] * 8)
    + f", Tuple(({_MATRIX}, {_VECTOR}, {_VECTOR}, {_VECTOR})), {_VECTOR}, "
    f"UniTuple({_VECTOR}, 3), {_VECTOR}, {_VECTOR}, "
    "Tuple((boolean, boolean, boolean, int64, int64, float64, float64)))"
)
"""The kernel's one signature: C-contiguous vectors and chain, other matrices of any layout."""


@functools.cache
def cartesian_kernel() -> numba.core.registry.CPUDispatcher:
    """The compiled :func:`cartesian_cycle`, loaded from the kernel cache or compiled once
    (:func:`hybrid_env.control.kernel_cache.compile_kernel`)."""
    return compile_kernel(cartesian_cycle, SIGNATURE)
