"""Rigid-body dynamics of a serial chain of revolute joints, as numba functions for the kernels.

The chain is described by two flat arrays built once from a Pinocchio model
(:class:`hybrid_env.control.arm_dynamics.ArmDynamics`):

* ``links`` (n, :data:`LINK_COLUMNS`), one row per joint ``j``, parent ``j − 1``: the joint's
  placement in its parent joint's frame (rotation, row-major 3 × 3, then translation, m), its unit
  axis in its own frame, the link's mass (kg), centre of mass in the joint frame (m), rotational
  inertia about the centre of mass in the joint frame (kg·m², row-major 3 × 3), the rotor
  inertia (armature, kg·m²) added to ``M``'s diagonal, and 1.0 where the joint moves the TCP
  (it supports the TCP's parent joint), else 0.0;
* ``frame`` (:data:`FRAME_SIZE`): the TCP frame's placement in its parent joint's frame
  (rotation, row-major, then translation, m), the index of that joint (0-based, as a float;
  −1 for a frame fixed to the world) and the gravity vector (m/s², world axes).

Every quantity is computed in world axes with spatial vectors at the world origin, linear part
first (Pinocchio's order): a motion is (linear velocity of the point at the origin, angular
velocity), a force is (force, moment about the origin). Joint ``j``'s motion subspace is
``S_j = (p_j × a_j, a_j)`` (``p_j`` its origin, ``a_j`` its world axis). With the link velocities
``v_k``, velocity-product accelerations ``a_k`` (plus ``−g``) and world inertias ``I_k``:

* recursive Newton–Euler: ``τ_j = S_jᵀ Σ_{k ≥ j} (I_k a_k + v_k ×* I_k v_k)``
  (``C(q, q̇) q̇ + g(q)``, Pinocchio's ``nonLinearEffects``; ``g`` alone with ``q̇ = 0``);
* composite rigid bodies: ``M_ij = S_iᵀ (Σ_{k ≥ j} I_k) S_j`` for ``i ≤ j``, plus the armature;
* ``C(q, q̇)ᵀ q̇ = −S_jᵀ (v_j ×* H_j)`` with ``H_j = Σ_{k ≥ j} I_k v_k``, the subtree's
  momentum: Pinocchio's Coriolis matrix satisfies ``Ṁ = C + Cᵀ``, and differentiating
  ``M = Σ_k J_kᵀ I_k J_k`` gives ``Ṁ q̇ = C q̇ − S_jᵀ (v_j ×* H_j)``.

Units: rad, rad/s, m, kg, N·m; rotation matrices map frame axes to world axes.
"""

from __future__ import annotations

import math

import numba
import numpy as np

LINK_COLUMNS = 30
"""Columns of a ``links`` row: placement rotation (9), translation (3), axis (3), mass (1),
centre of mass (3), inertia (9), armature (1), TCP support flag (1)."""
FRAME_SIZE = 16
"""Entries of ``frame``: placement rotation (9), translation (3), parent joint (1), gravity (3)."""

_jit = numba.njit(cache=False, fastmath=False, error_model="numpy")


@_jit
def _cross(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """``out = a × b`` (3-vectors; ``out`` must not alias ``a`` or ``b``)."""
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@_jit
def _motion_cross(v: np.ndarray, m: np.ndarray, out: np.ndarray) -> None:
    """``out = v × m`` for spatial motions (linear, angular)."""
    out[0] = v[4] * m[2] - v[5] * m[1] + v[1] * m[5] - v[2] * m[4]
    out[1] = v[5] * m[0] - v[3] * m[2] + v[2] * m[3] - v[0] * m[5]
    out[2] = v[3] * m[1] - v[4] * m[0] + v[0] * m[4] - v[1] * m[3]
    out[3] = v[4] * m[5] - v[5] * m[4]
    out[4] = v[5] * m[3] - v[3] * m[5]
    out[5] = v[3] * m[4] - v[4] * m[3]


@_jit
def _force_cross(v: np.ndarray, f: np.ndarray, out: np.ndarray) -> None:
    """``out = v ×* f``: a spatial motion (linear, angular) acting on a force (force, moment)."""
    out[0] = v[4] * f[2] - v[5] * f[1]
    out[1] = v[5] * f[0] - v[3] * f[2]
    out[2] = v[3] * f[1] - v[4] * f[0]
    out[3] = v[4] * f[5] - v[5] * f[4] + v[1] * f[2] - v[2] * f[1]
    out[4] = v[5] * f[3] - v[3] * f[5] + v[2] * f[0] - v[0] * f[2]
    out[5] = v[3] * f[4] - v[4] * f[3] + v[0] * f[1] - v[1] * f[0]


@_jit
def _inertia_apply(body: np.ndarray, m: np.ndarray, out: np.ndarray) -> None:
    """``out = I m``: a world inertia ``body`` = (mass, first moment ``s = m c`` (3), rotational
    inertia about the origin (9)) times a motion: ``(m v − s × ω, s × v + I_O ω)``."""
    mass = body[0]
    s0, s1, s2 = body[1], body[2], body[3]
    out[0] = mass * m[0] - (s1 * m[5] - s2 * m[4])
    out[1] = mass * m[1] - (s2 * m[3] - s0 * m[5])
    out[2] = mass * m[2] - (s0 * m[4] - s1 * m[3])
    for r in range(3):
        out[3 + r] = body[4 + 3 * r] * m[3] + body[5 + 3 * r] * m[4] + body[6 + 3 * r] * m[5]
    out[3] += s1 * m[2] - s2 * m[1]
    out[4] += s2 * m[0] - s0 * m[2]
    out[5] += s0 * m[1] - s1 * m[0]


@_jit
def _dot6(a: np.ndarray, b: np.ndarray) -> float:
    """The pairing of a motion and a force (power, W for unit rates)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


@_jit
def kinematics(
    q: np.ndarray,
    links: np.ndarray,
    frame: np.ndarray,
    subspace: np.ndarray,
    bodies: np.ndarray,
    tcp_position: np.ndarray,
    tcp_rotation: np.ndarray,
) -> None:
    """Forward kinematics: every joint's motion subspace, every link's world inertia, the TCP pose.

    Args:
        q: joint positions (rad), (n,).
        links: the chain (see the module documentation), (n, :data:`LINK_COLUMNS`).
        frame: the TCP frame (see the module documentation), (:data:`FRAME_SIZE`,).
        subspace: written, ``S_j`` (linear, angular; world axes, at the origin), (n, 6).
        bodies: written, each link's mass (kg), first moment (kg·m) and rotational inertia about
            the world origin (kg·m², row-major), world axes, (n, 13).
        tcp_position: written, the TCP's world position (m), (3,).
        tcp_rotation: written, the TCP's world rotation matrix, (3, 3).
    """
    n = q.shape[0]
    tcp_joint = int(frame[12])
    rotation = np.eye(3)
    position = np.zeros(3)
    placed = np.empty((3, 3))
    local = np.empty((3, 3))
    centre = np.empty(3)
    if tcp_joint < 0:
        for r in range(3):
            tcp_position[r] = frame[9 + r]
            for c in range(3):
                tcp_rotation[r, c] = frame[3 * r + c]
    for j in range(n):
        row = links[j]
        for r in range(3):
            total = 0.0
            for c in range(3):
                total += rotation[r, c] * row[9 + c]
            position[r] += total
        for r in range(3):
            for c in range(3):
                placed[r, c] = (
                    rotation[r, 0] * row[c]
                    + rotation[r, 1] * row[3 + c]
                    + rotation[r, 2] * row[6 + c]
                )
        x, y, z = row[12], row[13], row[14]
        cos, sin = math.cos(q[j]), math.sin(q[j])
        turn = 1.0 - cos
        local[0, 0] = cos + turn * x * x
        local[0, 1] = turn * x * y - sin * z
        local[0, 2] = turn * x * z + sin * y
        local[1, 0] = turn * x * y + sin * z
        local[1, 1] = cos + turn * y * y
        local[1, 2] = turn * y * z - sin * x
        local[2, 0] = turn * x * z - sin * y
        local[2, 1] = turn * y * z + sin * x
        local[2, 2] = cos + turn * z * z
        for r in range(3):
            subspace[j, 3 + r] = placed[r, 0] * x + placed[r, 1] * y + placed[r, 2] * z
            for c in range(3):
                rotation[r, c] = (
                    placed[r, 0] * local[0, c]
                    + placed[r, 1] * local[1, c]
                    + placed[r, 2] * local[2, c]
                )
        _cross(position, subspace[j, 3:], subspace[j, :3])
        mass = row[15]
        for r in range(3):
            centre[r] = position[r]
            for c in range(3):
                centre[r] += rotation[r, c] * row[16 + c]
        body = bodies[j]
        body[0] = mass
        squared = centre[0] ** 2 + centre[1] ** 2 + centre[2] ** 2
        for r in range(3):
            body[1 + r] = mass * centre[r]
            for c in range(3):
                total = 0.0
                for a in range(3):
                    for b in range(3):
                        total += rotation[r, a] * row[19 + 3 * a + b] * rotation[c, b]
                shift = squared if r == c else 0.0
                body[4 + 3 * r + c] = total + mass * (shift - centre[r] * centre[c])
        if j == tcp_joint:
            for r in range(3):
                tcp_position[r] = position[r]
                for c in range(3):
                    tcp_position[r] += rotation[r, c] * frame[9 + c]
                    tcp_rotation[r, c] = (
                        rotation[r, 0] * frame[c]
                        + rotation[r, 1] * frame[3 + c]
                        + rotation[r, 2] * frame[6 + c]
                    )


@_jit
def frame_jacobian(
    links: np.ndarray, subspace: np.ndarray, tcp_position: np.ndarray, jac: np.ndarray
) -> None:
    """The TCP Jacobian in ``LOCAL_WORLD_ALIGNED`` (6, n): rows 0-2 the TCP point's linear
    velocity, rows 3-5 the angular velocity (world axes) per unit joint rate; zero for the
    joints that do not move the TCP."""
    for j in range(subspace.shape[0]):
        moving = links[j, 29]
        axis = subspace[j, 3:]
        jac[0, j] = moving * (
            subspace[j, 0] + axis[1] * tcp_position[2] - axis[2] * tcp_position[1]
        )
        jac[1, j] = moving * (
            subspace[j, 1] + axis[2] * tcp_position[0] - axis[0] * tcp_position[2]
        )
        jac[2, j] = moving * (
            subspace[j, 2] + axis[0] * tcp_position[1] - axis[1] * tcp_position[0]
        )
        for r in range(3):
            jac[3 + r, j] = moving * axis[r]


@_jit
def bias_forces(
    qd: np.ndarray,
    subspace: np.ndarray,
    bodies: np.ndarray,
    gravity: np.ndarray,
    tau: np.ndarray,
    coriolis_t_qd: np.ndarray,
) -> None:
    """Recursive Newton–Euler at zero joint acceleration, after :func:`kinematics`.

    Args:
        qd: joint velocities (rad/s), (n,); zeros give the gravity torques ``g(q)``.
        subspace: the joints' motion subspaces from :func:`kinematics`, (n, 6).
        bodies: the links' world inertias from :func:`kinematics`, (n, 13).
        gravity: the gravity vector (m/s², world axes), (3,).
        tau: written, ``C(q, q̇) q̇ + g(q)`` (N·m), (n,).
        coriolis_t_qd: written, ``C(q, q̇)ᵀ q̇`` (N·m) of Pinocchio's Coriolis matrix, (n,).
    """
    n = qd.shape[0]
    velocity = np.zeros(6)
    acceleration = np.zeros(6)
    for r in range(3):
        acceleration[r] = -gravity[r]
    velocities = np.empty((n, 6))
    forces = np.empty((n, 6))
    momenta = np.empty((n, 6))
    rate = np.empty(6)
    product = np.empty(6)
    spent = np.empty(6)
    for j in range(n):
        for r in range(6):
            rate[r] = subspace[j, r] * qd[j]
            velocity[r] += rate[r]
            velocities[j, r] = velocity[r]
        _motion_cross(velocity, rate, product)
        for r in range(6):
            acceleration[r] += product[r]
        _inertia_apply(bodies[j], velocity, momenta[j])
        _inertia_apply(bodies[j], acceleration, forces[j])
        _force_cross(velocity, momenta[j], spent)
        for r in range(6):
            forces[j, r] += spent[r]
    for j in range(n - 1, -1, -1):
        if j + 1 < n:
            for r in range(6):
                forces[j, r] += forces[j + 1, r]
                momenta[j, r] += momenta[j + 1, r]
        tau[j] = _dot6(subspace[j], forces[j])
        _force_cross(velocities[j], momenta[j], spent)
        coriolis_t_qd[j] = -_dot6(subspace[j], spent)


@_jit
def mass_matrix(
    links: np.ndarray, subspace: np.ndarray, bodies: np.ndarray, mass: np.ndarray
) -> None:
    """The joint-space mass matrix ``M(q)`` (kg·m², full and symmetric, armature on the
    diagonal) by composite rigid bodies, after :func:`kinematics`; ``mass`` (n, n) is written."""
    n = subspace.shape[0]
    composite = np.zeros(13)
    force = np.empty(6)
    for j in range(n - 1, -1, -1):
        for r in range(13):
            composite[r] += bodies[j, r]
        _inertia_apply(composite, subspace[j], force)
        for i in range(j + 1):
            mass[i, j] = _dot6(subspace[i], force)
            mass[j, i] = mass[i, j]
        mass[j, j] += links[j, 28]


@_jit
def cholesky_inverse(matrix: np.ndarray, inverse: np.ndarray) -> bool:
    """``inverse = matrix⁻¹`` of a symmetric positive-definite matrix by its Cholesky factor
    ``L Lᵀ`` (``inverse = L⁻ᵀ L⁻¹``, full and symmetric); False (``inverse`` undefined) where
    a pivot is zero or negative (not positive definite). A NaN entry gives a NaN inverse and
    True, so the caller's finiteness checks report it as before."""
    n = matrix.shape[0]
    lower = np.zeros((n, n))
    for j in range(n):
        total = matrix[j, j]
        for k in range(j):
            total -= lower[j, k] * lower[j, k]
        if total <= 0.0:
            return False
        lower[j, j] = math.sqrt(total)
        for i in range(j + 1, n):
            total = matrix[i, j]
            for k in range(j):
                total -= lower[i, k] * lower[j, k]
            lower[i, j] = total / lower[j, j]
    solved = np.zeros((n, n))
    for c in range(n):
        for i in range(c, n):
            total = 1.0 if i == c else 0.0
            for k in range(c, i):
                total -= lower[i, k] * solved[k, c]
            solved[i, c] = total / lower[i, i]
    for i in range(n):
        for j in range(i, n):
            total = 0.0
            for k in range(j, n):
                total += solved[k, i] * solved[k, j]
            inverse[i, j] = total
            inverse[j, i] = total
    return True


@_jit
def model_terms(
    q: np.ndarray,
    qd: np.ndarray,
    links: np.ndarray,
    frame: np.ndarray,
    with_mass: bool,
    scratch: tuple[np.ndarray, np.ndarray],
    terms: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    coriolis_t_qd: np.ndarray,
) -> None:
    """The terms a control law needs at ``q`` (rad), ``qd`` (rad/s), written in place.

    Args:
        q: joint positions (rad), (n,).
        qd: joint velocities (rad/s), (n,).
        links: the chain (see the module documentation).
        frame: the TCP frame (see the module documentation).
        with_mass: whether to compute ``M`` (else ``terms[4]`` is left as it is).
        scratch: written, the motion subspaces (n, 6) and link inertias (n, 13) of
            :func:`kinematics` (for :func:`bias_forces` at other velocities).
        terms: written, the TCP's world position (m) (3,), rotation (3, 3), Jacobian (6, n),
            ``C(q, q̇) q̇ + g(q)`` (N·m) (n,) and ``M(q)`` (n, n).
        coriolis_t_qd: written, ``C(q, q̇)ᵀ q̇`` (N·m), (n,).
    """
    subspace, bodies = scratch
    position, rotation, jac, bias, mass = terms
    kinematics(q, links, frame, subspace, bodies, position, rotation)
    frame_jacobian(links, subspace, position, jac)
    bias_forces(qd, subspace, bodies, frame[13:16], bias, coriolis_t_qd)
    if with_mass:
        mass_matrix(links, subspace, bodies, mass)
