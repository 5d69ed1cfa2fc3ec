"""Physics steps that follow a sampled reference, the reference guard's check included, in one
compiled (numba) call.

A skill that follows a precomputed reference (the reach along its planned path) does, at every
1 ms step ``j``: the env's ``set_reference`` of sample ``first + j`` (position, quaternion,
twist) through the reference guard, the controller's ``set_nullspace`` of that sample's joint
configuration, and the env's ``physics_step``. :func:`run_stream` does the same in one call: for
each sample it reads the measured TCP pose (``site_xpos`` and ``mju_mat2Quat`` of ``site_xmat``,
as :func:`hybrid_env.fine.tcp_pose`), makes the guard's checks on the same floats in the same
order as :meth:`hybrid_env.control.guard.ReferenceGuard.apply`, and where the guard passes the
sample unchanged writes the controller's targets as ``set_reference`` and ``set_nullspace``
write them and runs one physics step of :func:`~hybrid_env.envs.substep_kernel.run_substeps`.
So the simulation is the same to the bit as the step-by-step calls.

It stops before a sample the guard would hold back or that is not a finite pose
(:data:`STOP_GUARD`: the caller makes that step itself, through the guard, which records the
limitation or raises), before a step whose control law failed, and after a step at which a
safety monitor triggered or the simulation became unstable (:data:`STOP_PHYSICS`).

Units: m, rad, s, N, N·m; quaternions (w, x, y, z); world frame.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numba
import numpy as np
from numba.core import types

from hybrid_env.control import guard as guard_module
from hybrid_env.control.cartesian_kernel import STATUS_GAINS_SETTLED, STATUS_QUAT_SETTLED
from hybrid_env.control.guard import INSIDE
from hybrid_env.control.kernel_cache import compile_kernel
from hybrid_env.envs import substep_kernel
from hybrid_env.envs.native_mujoco import _pointer, load_libmujoco
from hybrid_env.envs.substep_kernel import PHYSICS_ARGUMENTS, run_substeps
from skills import spatial
from skills.spatial import SMALL_ANGLE

STOP_DONE = 0
"""Every requested step ran."""
STOP_GUARD = 1
"""The next sample is one the guard would hold back, or not a finite pose; it did not run."""
STOP_PHYSICS = 2
"""A control law failed (that step did not run), or after a step a safety monitor triggered
or the simulation became unstable."""

_jit = numba.njit(cache=False, fastmath=False, error_model="numpy")
_physics = _jit(run_substeps)
_mat2quat = types.ExternalFunction("mju_mat2Quat", types.void(types.voidptr, types.voidptr))


@_jit
def _finite(row: np.ndarray) -> bool:
    """Whether every entry of ``row`` is finite."""
    return bool(np.isfinite(row).all())


@_jit
def _clamp(value: float, low: float, high: float) -> float:
    """``min(max(value, low), high)`` as Python's built-ins pick among equal values."""
    if low > value:
        value = low
    if high < value:
        value = high
    return value


@_jit
def _free(
    lead: tuple[float, float, float], stiffness: np.ndarray, limit: float, wrench: np.ndarray
) -> bool:
    """Whether the guard's lead scaling leaves ``lead`` as it is (its norm within ``limit``,
    ``|K_i l_i|`` within ``wrench``): :func:`hybrid_env.control.guard._scale` returns 1."""
    lx, ly, lz = lead
    norm = math.sqrt(lx * lx + ly * ly + lz * lz)
    return (
        norm <= limit
        and abs(stiffness[0] * lx) <= wrench[0]
        and abs(stiffness[1] * ly) <= wrench[1]
        and abs(stiffness[2] * lz) <= wrench[2]
    )


@_jit
def _rotation_lead(reference: np.ndarray, tcp: np.ndarray) -> tuple[float, float, float]:
    """The rotation vector of ``reference ⊗ tcp⁻¹`` (rad, world axes), the guard's operations
    (:func:`skills.spatial.multiply_tuple`, :func:`hybrid_env.control.guard._rotation_vector`)."""
    aw, ax, ay, az = reference[0], reference[1], reference[2], reference[3]
    bw, bx, by, bz = tcp[0], -tcp[1], -tcp[2], -tcp[3]
    w = aw * bw - ax * bx - ay * by - az * bz
    x = aw * bx + ax * bw + ay * bz - az * by
    y = aw * by - ax * bz + ay * bw + az * bx
    z = aw * bz + ax * by - ay * bx + az * bw
    norm = math.sqrt((x * x + z * z) + y * y)
    scale = math.atan2(norm, abs(w)) / norm if norm > SMALL_ANGLE else 1.0 / abs(w)
    signed = -scale if w < 0.0 else scale
    return 2.0 * (signed * x), 2.0 * (signed * y), 2.0 * (signed * z)


@_jit
def _passed(
    k: int,
    stream: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    guard: tuple[np.ndarray, np.ndarray, np.ndarray, float, float],
    tcp: tuple[np.ndarray, np.ndarray],
    stiffness: np.ndarray,
    tcp_quat: np.ndarray,
) -> tuple[bool, tuple[float, float, float], float, tuple[float, ...]]:
    """Whether the guard passes sample ``k`` unchanged (a finite pose, inside the workspace,
    no lead limit binding at the target ``stiffness``); its workspace-clamped position, its
    quaternion's norm, and its lead and rotation lead (m, rad)."""
    positions, quaternions, twists, nullspace = stream
    low, high, wrench, max_lead, max_rotation = guard
    xpos, xmat = tcp
    sample = quaternions[k]
    qw, qx, qy, qz = sample[0], sample[1], sample[2], sample[3]
    px, py, pz = positions[k, 0], positions[k, 1], positions[k, 2]
    inside = (_clamp(px, low[0], high[0]), _clamp(py, low[1], high[1]), _clamp(pz, low[2], high[2]))
    norm = math.sqrt(((qw * qw + qx * qx) + qy * qy) + qz * qz)
    if not (
        _finite(positions[k]) and _finite(sample) and _finite(twists[k]) and _finite(nullspace[k])
    ):
        return False, inside, norm, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    outside = max(abs(inside[0] - px), abs(inside[1] - py), abs(inside[2] - pz))
    _mat2quat(_pointer(tcp_quat.ctypes.data), _pointer(xmat.ctypes.data))
    lead = (inside[0] - xpos[0], inside[1] - xpos[1], inside[2] - xpos[2])
    rotation = _rotation_lead(sample, tcp_quat)
    passes = (
        norm >= 1e-9
        and outside <= INSIDE
        and _free(lead, stiffness[0:3], max_lead, wrench[0:3])
        and _free(rotation, stiffness[3:6], max_rotation, wrench[3:6])
    )
    return passes, inside, norm, lead + rotation


def run_stream(
    count: int,
    first: int,
    stream: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    guard: tuple[np.ndarray, np.ndarray, np.ndarray, float, float],
    tcp: tuple[np.ndarray, np.ndarray],
    record: tuple[np.ndarray, np.ndarray, np.ndarray],
    physics: tuple[object, ...],
) -> tuple[int, int, int, int, bool, bool, bool, bool, int, int, float, float]:
    """Up to ``count`` physics steps following samples ``first``, ``first + 1``, … (module
    documentation).

    Args:
        count: the steps to run.
        first: the sample of the first step.
        stream: the samples: positions (T, 3, m), quaternions (T, 4), twists (T, 6, m/s then
            rad/s) and nullspace configurations (T, n, rad).
        guard: the guard's workspace box (3,) low and high (m), its wrench limit (6,: N then
            N·m), its lead limit (m) and rotation lead limit (rad).
        tcp: the TCP site's rows of ``MjData.site_xpos`` (3,) and ``site_xmat`` (9,).
        record: written for every step run: the arm's joint positions (count, n, rad) and
            velocities (count, n, rad/s) after it, and the last passed sample's guard lead
            and rotation lead (6,: m then rad).
        physics: the arguments of :func:`~hybrid_env.envs.substep_kernel.run_substeps` after
            ``n_substeps`` (the controller's arrays are its own: the targets are written into
            them).

    Returns:
        The steps run, why it stopped (``STOP_*``), the OR of the steps' law status bits,
        the status of a law that failed (0 if none), the gains' and the reference
        orientation's moving flags after the last step, whether a torque saturated, whether
        the simulation became unstable, and the safety monitor's code, joint, value and limit.
    """
    native, state, arm, sensed, controller, tau, safety, monitor, saturated = physics
    q_out, qd_out, lead_out = record
    qpos_address, dof_address = arm[0], arm[1]
    arrays, options = controller
    gains_target, targets_target, quat_target = arrays[3], arrays[6], arrays[9]
    gains_moving, quat_moving, limit_wrench, damping, projector, reference, regular = options
    n = qpos_address.shape[0]
    tcp_quat = np.empty(4)
    done, stop, statuses, failure, unstable = 0, STOP_DONE, 0, 0, False
    code, joint, value, limit = 0, 0, 0.0, 0.0
    for j in range(count):
        k = first + j
        passes, inside, norm, leads = _passed(k, stream, guard, tcp, gains_target, tcp_quat)
        if not passes:
            stop = STOP_GUARD
            break
        for i in range(3):
            targets_target[n + 6 + i] = inside[i]
        for i in range(4):
            quat_target[i] = stream[1][k, i] / norm
        for i in range(6):
            targets_target[n + 9 + i] = stream[2][k, i]
            lead_out[i] = leads[i]
        for i in range(n):
            targets_target[i] = stream[3][k, i]
        flags = (gains_moving, True, limit_wrench, damping, projector, reference, regular)
        ran, status, failure, saturated, unstable, code, joint, value, limit = _physics(
            1, native, state, arm, sensed, (arrays, flags), tau, safety, monitor, saturated
        )
        if not ran:
            quat_moving, stop = True, STOP_PHYSICS
            break
        statuses |= status
        gains_moving &= not status & STATUS_GAINS_SETTLED
        quat_moving = not status & STATUS_QUAT_SETTLED
        for i in range(n):
            q_out[j, i] = state[0][qpos_address[i]]
            qd_out[j, i] = state[1][dof_address[i]]
        done = j + 1
        if code or unstable:
            stop = STOP_PHYSICS
            break
    return (
        done,
        stop,
        statuses,
        failure,
        gains_moving,
        quat_moving,
        saturated,
        unstable,
        code,
        joint,
        value,
        limit,
    )


_MATRIX = "float64[:, ::1]"
_VECTOR = "float64[::1]"
SIGNATURE = (
    "Tuple((int64, int64, int64, int64, boolean, boolean, boolean, boolean, int64, int64, "
    "float64, float64))("
    f"int64, int64, UniTuple({_MATRIX}, 4), "
    f"Tuple(({_VECTOR}, {_VECTOR}, {_VECTOR}, float64, float64)), UniTuple({_VECTOR}, 2), "
    f"Tuple(({_MATRIX}, {_MATRIX}, {_VECTOR})), Tuple(({PHYSICS_ARGUMENTS})))"
)
"""The kernel's one signature (C-contiguous arrays; the recorded rows may be a block of a
larger array's rows)."""

SOURCES: tuple[Path, ...] = (
    *substep_kernel.SOURCES,
    *(
        Path(module.__file__)
        for module in (substep_kernel, guard_module, spatial)
        if module.__file__ is not None
    ),
)
"""The files of the functions and constants the kernel uses, stamped into its cache entry."""


@functools.cache
def stream_kernel() -> numba.core.registry.CPUDispatcher:
    """The compiled :func:`run_stream`, loaded from the kernel cache or compiled once
    (:func:`hybrid_env.control.kernel_cache.compile_kernel`), libmujoco loaded first.

    Raises:
        NativeMujocoError: no libmujoco to bind ``mj_step`` and ``mju_mat2Quat`` to.
    """
    load_libmujoco()
    return compile_kernel(run_stream, SIGNATURE, SOURCES)
