"""The arm's rigid-body dynamics from its Pinocchio model, compiled (numba) instead of Pinocchio.

:func:`chain_arrays` reads a Pinocchio model of a serial chain of revolute joints once into the
two flat arrays of :mod:`hybrid_env.control.rigid_body` (joint placements and axes, link
inertias, armature, the TCP frame's placement and gravity). The compiled controllers' kernels
(:func:`hybrid_env.control.cartesian_kernel.cartesian_cycle`,
:func:`hybrid_env.safety.kernel.safety_cycle`) take these arrays and compute the model's terms
themselves, so a control cycle makes no Pinocchio call. :class:`ArmDynamics` evaluates the same
functions in one compiled call (:func:`arm_terms`) and returns them: it is what they are tested
against Pinocchio with.

Frames and units: world axes; rad, rad/s, m, kg, N·m; the Jacobian is Pinocchio's
``LOCAL_WORLD_ALIGNED`` one of the TCP frame (linear rows, then angular).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numba
import numpy as np
import pinocchio as pin

from hybrid_env.control.errors import ControllerModelError
from hybrid_env.control.kernel_cache import compile_kernel
from hybrid_env.control.rigid_body import (
    FRAME_SIZE,
    LINK_COLUMNS,
    bias_forces,
    cholesky_inverse,
    frame_jacobian,
    kinematics,
    mass_matrix,
)


def chain_arrays(model: pin.Model, frame_id: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``links`` and ``frame`` arrays of :mod:`hybrid_env.control.rigid_body` for ``model``
    and its frame ``frame_id`` (the TCP).

    Raises:
        ControllerModelError: ``model`` is not a serial chain of one-axis revolute joints
            (joint ``j``'s parent is ``j − 1``, configuration index ``j − 1``), or the frame is
            unknown.
    """
    n = model.njoints - 1
    if not 0 <= frame_id < model.nframes:
        raise ControllerModelError(
            f"frame_id must be in [0, {model.nframes - 1}] (the model's frames), got {frame_id}"
        )
    if n < 1 or model.nq != n or model.nv != n:
        raise ControllerModelError(
            f"model {model.name!r} is not a chain of one-degree-of-freedom joints "
            f"(njoints = {model.njoints}, nq = {model.nq}, nv = {model.nv})"
        )
    links = np.zeros((n, LINK_COLUMNS))
    frame = model.frames[frame_id]
    support = set(model.supports[frame.parentJoint])
    for j in range(1, n + 1):
        joint = model.joints[j]
        data = joint.createData()
        joint.calc(data, np.zeros(model.nq))
        subspace = np.array(data.S).ravel()
        if (
            model.parents[j] != j - 1
            or joint.idx_q != j - 1
            or joint.idx_v != j - 1
            or subspace.shape != (6,)
            or np.any(subspace[:3] != 0.0)
            or not np.isclose(np.linalg.norm(subspace[3:]), 1.0, rtol=0.0, atol=1e-12)
        ):
            raise ControllerModelError(
                f"model {model.name!r}: joint {j} ({model.names[j]!r}, {joint.shortname()}) is "
                "not a revolute joint of a serial chain; the compiled dynamics need one"
            )
        placement = model.jointPlacements[j]
        inertia = model.inertias[j]
        links[j - 1, 0:9] = placement.rotation.ravel()
        links[j - 1, 9:12] = placement.translation
        links[j - 1, 12:15] = subspace[3:]
        links[j - 1, 15] = inertia.mass
        links[j - 1, 16:19] = inertia.lever
        links[j - 1, 19:28] = inertia.inertia.ravel()
        links[j - 1, 28] = model.armature[j - 1]
        links[j - 1, 29] = 1.0 if j in support else 0.0
    frame_array = np.empty(FRAME_SIZE)
    frame_array[0:9] = frame.placement.rotation.ravel()
    frame_array[9:12] = frame.placement.translation
    frame_array[12] = frame.parentJoint - 1
    frame_array[13:16] = model.gravity.linear
    return links, frame_array


def arm_terms(
    q: np.ndarray,
    qd: np.ndarray,
    links: np.ndarray,
    frame: np.ndarray,
    pose: tuple[np.ndarray, np.ndarray, np.ndarray],
    torques: np.ndarray,
    matrices: np.ndarray,
) -> bool:
    """Every model term at ``q`` (rad), ``qd`` (rad/s), written into the output arrays.

    Args:
        q: joint positions (rad), (n,).
        qd: joint velocities (rad/s), (n,).
        links: the chain, from :func:`chain_arrays`.
        frame: the TCP frame, from :func:`chain_arrays`.
        pose: written: the TCP's world position (m) (3,), rotation (3, 3) and Jacobian (6, n).
        torques: written, (3, n): ``C q̇ + g``, ``g`` and ``Cᵀ q̇`` (N·m).
        matrices: written, (2, n, n): ``M`` and ``M⁻¹``.

    Returns:
        Whether ``M`` was positive definite (else ``M⁻¹`` is undefined).
    """
    position, rotation, jac = pose
    n = q.shape[0]
    subspace = np.empty((n, 6))
    bodies = np.empty((n, 13))
    kinematics(q, links, frame, subspace, bodies, position, rotation)
    frame_jacobian(links, subspace, position, jac)
    bias_forces(qd, subspace, bodies, frame[13:16], torques[0], torques[2])
    bias_forces(np.zeros(n), subspace, bodies, frame[13:16], torques[1], np.empty(n))
    mass_matrix(links, subspace, bodies, matrices[0])
    return cholesky_inverse(matrices[0], matrices[1])


_VECTOR = "float64[::1]"
SIGNATURE = (
    f"boolean({_VECTOR}, {_VECTOR}, float64[:, ::1], {_VECTOR}, "
    "Tuple((float64[::1], float64[:, ::1], float64[:, ::1])), float64[:, ::1], float64[:, :, ::1])"
)
"""The kernel's one signature: C-contiguous arrays."""


@functools.cache
def arm_terms_kernel() -> numba.core.registry.CPUDispatcher:
    """The compiled :func:`arm_terms`, loaded from the kernel cache or compiled once."""
    return compile_kernel(arm_terms, SIGNATURE)


@dataclass(frozen=True)
class ArmTerms:
    """The model's terms at one state (world axes)."""

    position: np.ndarray
    """The TCP's position (m), (3,)."""
    rotation: np.ndarray
    """The TCP's rotation matrix, (3, 3)."""
    jacobian: np.ndarray
    """The TCP Jacobian, linear rows then angular (``LOCAL_WORLD_ALIGNED``), (6, n)."""
    nonlinear: np.ndarray
    """``C(q, q̇) q̇ + g(q)`` (N·m), Pinocchio's ``nonLinearEffects``, (n,)."""
    gravity: np.ndarray
    """``g(q)`` (N·m), (n,)."""
    coriolis_t_qd: np.ndarray
    """``C(q, q̇)ᵀ q̇`` (N·m) of Pinocchio's Coriolis matrix, (n,)."""
    mass: np.ndarray
    """``M(q)`` (kg·m², with the armature), full and symmetric, (n, n)."""
    mass_inverse: np.ndarray
    """``M(q)⁻¹``, full and symmetric, (n, n)."""


class ArmDynamics:
    """The compiled dynamics of a Pinocchio model's serial revolute chain and one frame.

    Args:
        model: the Pinocchio model (e.g. the controller's, possibly with a payload).
        frame_id: the frame whose pose and Jacobian are computed (the TCP).

    Raises:
        ControllerModelError: an unsupported model or an unknown frame (:func:`chain_arrays`).
    """

    def __init__(self, model: pin.Model, frame_id: int) -> None:
        self.links, self.frame = chain_arrays(model, frame_id)
        self._kernel = arm_terms_kernel()

    @property
    def nv(self) -> int:
        """The number of joints."""
        return self.links.shape[0]

    def terms(self, q: np.ndarray, qd: np.ndarray) -> ArmTerms:
        """Every term at the joint positions ``q`` (rad) and velocities ``qd`` (rad/s).

        Raises:
            ControllerModelError: ``M(q)`` is not positive definite (a model with massless links).
        """
        n = self.nv
        pose = (np.empty(3), np.empty((3, 3)), np.empty((6, n)))
        torques = np.empty((3, n))
        matrices = np.empty((2, n, n))
        q_arr = np.ascontiguousarray(q, dtype=float)
        qd_arr = np.ascontiguousarray(qd, dtype=float)
        if not self._kernel(q_arr, qd_arr, self.links, self.frame, pose, torques, matrices):
            raise ControllerModelError(f"the mass matrix is not positive definite at q = {q!r}")
        return ArmTerms(*pose, torques[0], torques[1], torques[2], matrices[0], matrices[1])
