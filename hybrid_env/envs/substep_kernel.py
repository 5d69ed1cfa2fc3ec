"""All the physics steps of one low-level env step in one compiled (numba) call.

:func:`run_substeps` does, for each 1 ms physics step, what the env's hooks do
(:meth:`~hybrid_env.envs.assembly.IiwaBlockAssemblyEnv.physics_step` on an ideal robot with the
compiled controller): read the arm's joint sensors (exact), the Cartesian impedance law
(:func:`~hybrid_env.control.cartesian_kernel.cartesian_law`), the torques into ``ctrl``, the
monitor's saturation check (:func:`~hybrid_env.envs.monitor_kernel.torque_reached`),
``mj_step`` (:func:`~hybrid_env.envs.native_mujoco.mj_step`), the safety controller's observer
and monitors (:func:`~hybrid_env.safety.kernel.safety_update`) and the monitor's contact peaks
and bad-state check (:func:`~hybrid_env.envs.monitor_kernel.substep_facts`): the same functions
on the same arrays in the same order, so the results are those of the per-step hooks to the
last bit. Where the controller's model is the safety controller's (the same chain arrays), the
model's terms the observer computes after a step are the ones the law needs before the next
(the same state), and are computed once.

It stops early, after the step's monitor work, when a safety monitor triggered or the
simulation became unstable, and before a step whose law failed (no torque written), so that the
caller handles these as the hooks do.

Units: rad, rad/s, N·m, N, s.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numba
import numpy as np

from hybrid_env.control import cartesian_kernel
from hybrid_env.control.cartesian_kernel import (
    STATUS_DAMPING_FAILED,
    STATUS_GAINS_SETTLED,
    STATUS_MASS_FAILED,
    STATUS_PROJECTION_FAILED,
    STATUS_QUAT_SETTLED,
    cartesian_law,
)
from hybrid_env.control.kernel_cache import compile_kernel
from hybrid_env.control.rigid_body import bias_forces, model_terms
from hybrid_env.envs import monitor_kernel, native_mujoco
from hybrid_env.envs.monitor_kernel import substep_facts, torque_reached
from hybrid_env.envs.native_mujoco import (
    constraint_forces,
    contact_fields,
    load_libmujoco,
    mj_step,
)
from hybrid_env.safety import kernel as safety_kernel
from hybrid_env.safety.kernel import safety_update

STATUS_FAILED = STATUS_MASS_FAILED | STATUS_DAMPING_FAILED | STATUS_PROJECTION_FAILED
"""The status bits of a law that wrote no torque."""

_jit = numba.njit(cache=False, fastmath=False, error_model="numpy")
_contact_peaks = _jit(substep_facts)
_saturated = _jit(torque_reached)


def run_substeps(
    n_substeps: int,
    native: tuple[int, int, np.ndarray],
    state: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    arm: tuple[np.ndarray, np.ndarray, np.ndarray],
    sensed: tuple[np.ndarray, np.ndarray, np.ndarray],
    controller: tuple[tuple[object, ...], tuple[bool, bool, bool, int, int, float, float]],
    tau: np.ndarray,
    safety: tuple[bool, bool, tuple[object, ...]],
    monitor: tuple[np.ndarray, ...],
    saturated: bool,
) -> tuple[int, int, int, bool, bool, int, int, float, float]:
    """Up to ``n_substeps`` physics steps with the env's per-step work (module documentation).

    Args:
        n_substeps: the physics steps to run.
        native: ``MjModel._address``, ``MjData._address`` and the
            :meth:`~hybrid_env.envs.native_mujoco.DataLayout.as_array` offsets.
        state: ``MjData``'s ``qpos``, ``qvel``, ``ctrl``, ``qfrc_actuator``, ``qfrc_damper``
            (whole) and ``warning.number``.
        arm: the arm joints' qpos and dof addresses and the arm motors' ids (int64).
        sensed: the joint sensors' readings, written as they read at each step: joint
            positions (rad), velocities (rad/s), joint torques (N·m), each (n,).
        controller: the Cartesian controller's kernel arrays (the arguments of
            :func:`~hybrid_env.control.cartesian_kernel.cartesian_cycle` from ``links`` to
            ``error``) and its options (the moving flags as they are now).
        tau: the torque commanded (N·m), (n,), written at each step.
        safety: whether the safety controller watches, whether its model is the
            controller's, and its kernel arrays (the arguments of
            :func:`~hybrid_env.safety.kernel.safety_cycle` from ``links`` to ``scalars``).
        monitor: the simulation monitor's bad-state warning indices, robot-geom flags,
            contact categories, step and episode peaks (N, raised in place), torque limits
            at which a torque counts as saturated (N·m), and the audit's arm dof addresses,
            speed limits (rad/s), speed ratios and force-stretch state (updated in place;
            :func:`~hybrid_env.envs.monitor_kernel.substep_facts`).
        saturated: whether a torque saturated earlier in this env step.

    Returns:
        The physics steps run, the OR of their laws' status bits, the status of a law that
        failed before its step (0 if none), whether a torque saturated, whether the
        simulation became unstable, and the safety monitor's code, joint, value and limit
        (:func:`~hybrid_env.safety.kernel.safety_cycle`; code 0 if none triggered).
    """
    model, data, layout = native
    qpos, qvel, ctrl, qfrc_actuator, qfrc_damper, warnings = state
    qpos_address, dof_address, ctrl_address = arm
    sensed_q, sensed_qd, sensed_torque = sensed
    arrays, options = controller
    links, frame, gains, gains_target, gains_factor = arrays[:5]
    targets, targets_target, targets_factor, quat, quat_target = arrays[5:10]
    derived, max_wrench, limiter, error = arrays[10:]
    gains_moving, quat_moving, limit_wrench, damping, projector, reference, regular = options
    watching, shared, safety_arrays = safety
    safety_links, safety_frame, observer, jacobian, mass, monitors, at_torque, scalars = (
        safety_arrays
    )
    bad_state, robot, category, step_peaks, episode_peaks, torque_limit = monitor[:6]
    audit_dof, speed_limit, speed_ratio, stretch = monitor[6:]
    n = sensed_q.shape[0]
    dynamic = damping == cartesian_kernel.DAMPING_INERTIA or (
        projector == cartesian_kernel.PROJECTOR_DYNAMIC
    )
    scratch = (np.empty((n, 6)), np.empty((n, 13)))
    terms = (np.empty(3), np.empty((3, 3)), np.empty((6, n)), np.empty(n), np.empty((n, n)))
    observed = (np.empty(3), np.empty((3, 3)), jacobian, np.empty(n), mass)
    coriolis_t_qd = np.empty(n)
    gravity = np.empty(n)
    zeros = np.zeros(n)
    q = np.empty(n)
    qd = np.empty(n)
    known = False
    statuses = 0
    code, joint, value, limit = 0, 0, 0.0, 0.0
    for step in range(n_substeps):
        for i in range(n):
            sensed_q[i] = qpos[qpos_address[i]]
            sensed_qd[i] = qvel[dof_address[i]]
            sensed_torque[i] = qfrc_actuator[dof_address[i]] + qfrc_damper[dof_address[i]]
        if not known:
            model_terms(sensed_q, sensed_qd, links, frame, dynamic, scratch, terms, coriolis_t_qd)
        status = cartesian_law(
            sensed_q,
            sensed_qd,
            terms,
            (gains, gains_target, gains_factor),
            (targets, targets_target, targets_factor),
            (quat, quat_target),
            derived,
            max_wrench,
            limiter,
            error,
            tau,
            (gains_moving, quat_moving, limit_wrench, damping, projector, reference, regular),
        )
        if status & STATUS_FAILED:
            return step, statuses, status, saturated, False, 0, 0, 0.0, 0.0
        statuses |= status
        gains_moving &= not status & STATUS_GAINS_SETTLED
        quat_moving &= not status & STATUS_QUAT_SETTLED
        for i in range(n):
            ctrl[ctrl_address[i]] = tau[i]
        if not saturated and _saturated(tau, torque_limit):
            saturated = True
        mj_step(model, data)
        known = False
        if watching:
            for i in range(n):
                q[i] = qpos[qpos_address[i]]
                qd[i] = qvel[dof_address[i]]
            model_terms(q, qd, safety_links, safety_frame, True, scratch, observed, coriolis_t_qd)
            bias_forces(zeros, scratch[0], scratch[1], safety_frame[13:16], gravity, np.empty(n))
            code, joint, value, limit = safety_update(
                q,
                qd,
                tau,
                tau,
                observer,
                (jacobian, mass, coriolis_t_qd, gravity),
                monitors,
                at_torque,
                scalars,
                True,
            )
            if shared:
                terms[0][:] = observed[0]
                terms[1][:, :] = observed[1]
                terms[2][:, :] = jacobian
                terms[3][:] = observed[3]
                terms[4][:, :] = mass
                known = True
        geom, efc_address = contact_fields(data, layout)
        efc_force = constraint_forces(data, layout)
        unstable = _contact_peaks(
            warnings,
            bad_state,
            geom,
            efc_address,
            efc_force,
            robot,
            category,
            step_peaks,
            episode_peaks,
            qvel,
            audit_dof,
            speed_limit,
            speed_ratio,
            stretch,
        )
        if code or unstable:
            return step + 1, statuses, 0, saturated, unstable, code, joint, value, limit
    return n_substeps, statuses, 0, saturated, False, 0, 0, 0.0, 0.0


_VECTOR = "float64[::1]"
_MATRIX = "float64[:, ::1]"
_INDEX = "int64[::1]"
_CONTROLLER = (
    f"Tuple((Tuple((float64[:, ::1], {_VECTOR}, "
    + ", ".join([_VECTOR] * 8)
    + f", Tuple(({_MATRIX}, {_VECTOR}, {_VECTOR}, {_VECTOR})), {_VECTOR}, "
    f"UniTuple({_VECTOR}, 3), {_VECTOR})), "
    "Tuple((boolean, boolean, boolean, int64, int64, float64, float64))))"
)
_SAFETY = (
    f"Tuple((boolean, boolean, Tuple((float64[:, ::1], {_VECTOR}, UniTuple({_VECTOR}, 5), "
    f"{_MATRIX}, {_MATRIX}, UniTuple({_VECTOR}, 6), {_VECTOR}, UniTuple(float64, 6)))))"
)
PHYSICS_ARGUMENTS = (
    f"Tuple((int64, int64, {_INDEX})), "
    f"Tuple(({_VECTOR}, {_VECTOR}, {_VECTOR}, {_VECTOR}, {_VECTOR}, int32[:])), "
    f"UniTuple({_INDEX}, 3), UniTuple({_VECTOR}, 3), {_CONTROLLER}, {_VECTOR}, {_SAFETY}, "
    f"Tuple(({_INDEX}, boolean[::1], {_INDEX}, {_VECTOR}, {_VECTOR}, {_VECTOR}, {_INDEX}, "
    f"{_VECTOR}, {_VECTOR}, {_VECTOR})), boolean"
)
"""The types of :func:`run_substeps`' arguments after ``n_substeps``, as a numba signature
fragment (a kernel that calls it takes them too)."""
SIGNATURE = (
    "Tuple((int64, int64, int64, boolean, boolean, int64, int64, float64, float64))("
    f"int64, {PHYSICS_ARGUMENTS})"
)
"""The kernel's one signature: C-contiguous arrays but MuJoCo's strided warning counters."""

SOURCES: tuple[Path, ...] = tuple(
    Path(module.__file__)
    for module in (cartesian_kernel, safety_kernel, monitor_kernel, native_mujoco)
    if module.__file__ is not None
)
"""The files of the functions the kernel calls, stamped into its cache entry."""


@functools.cache
def substep_kernel() -> numba.core.registry.CPUDispatcher:
    """The compiled :func:`run_substeps`, loaded from the kernel cache or compiled once
    (:func:`hybrid_env.control.kernel_cache.compile_kernel`), libmujoco loaded first.

    Raises:
        NativeMujocoError: no libmujoco to bind ``mj_step`` to.
    """
    load_libmujoco()
    return compile_kernel(run_substeps, SIGNATURE, SOURCES)
