"""The safety controller's per-cycle work, model terms included, as one compiled (numba) kernel.

:func:`safety_cycle` computes the observer's model terms (``M``, ``C(q, q̇)ᵀ q̇``, ``g`` and the
TCP Jacobian, by :mod:`hybrid_env.control.rigid_body` on the arrays of
:func:`hybrid_env.control.arm_dynamics.chain_arrays`, in place of Pinocchio's calls), then does
:meth:`hybrid_env.safety.observer.MomentumObserver.update` followed,
while the robot runs, by :meth:`hybrid_env.safety.monitors.Monitors.check` without its TCP-force
collision check (a least-squares solve the caller does where a TCP force limit is configured):
the same formulas in the same order, on the two objects' own arrays, in place. It returns which
monitor triggered (``MONITOR_*``, 0 for none) with the joint (−1 for the TCP), the value and the
limit; the caller turns that into a :class:`~hybrid_env.safety.stops.SafetyStop`.

Units: rad, rad/s, N·m, m/s, s; the Jacobian's rows are linear then angular, world axes.
"""

from __future__ import annotations

import functools
import math

import numba
import numpy as np

from hybrid_env.control.kernel_cache import compile_kernel
from hybrid_env.control.rigid_body import bias_forces, model_terms

MONITOR_NONE = 0
MONITOR_AXIS_RANGE = 1
MONITOR_AXIS_VELOCITY = 2
MONITOR_CARTESIAN_VELOCITY = 3
MONITOR_AXIS_TORQUE = 4
MONITOR_COLLISION = 5
MONITOR_NAMES: dict[int, tuple[str, str]] = {
    MONITOR_AXIS_RANGE: ("axis_range", "rad"),
    MONITOR_AXIS_VELOCITY: ("axis_velocity", "rad/s"),
    MONITOR_CARTESIAN_VELOCITY: ("cartesian_velocity", "m/s"),
    MONITOR_AXIS_TORQUE: ("axis_torque", "N·m"),
    MONITOR_COLLISION: ("collision", "N·m"),
}
"""The monitors' configuration names and units by their kernel codes."""

_jit = numba.njit(cache=False, fastmath=False, error_model="numpy")


def safety_cycle(
    q: np.ndarray,
    qd: np.ndarray,
    applied: np.ndarray,
    commanded: np.ndarray,
    links: np.ndarray,
    frame: np.ndarray,
    observer: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    jacobian: np.ndarray,
    mass: np.ndarray,
    monitors: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    at_torque: np.ndarray,
    scalars: tuple[float, float, float, float, float, float],
    check: bool,
) -> tuple[int, int, float, float]:
    """One safety cycle at the measured state, in place (see the module documentation).

    Args:
        q: joint positions (rad), (n,).
        qd: joint velocities (rad/s), (n,).
        applied: the torque applied over the cycle that led to this state (N·m), (n,).
        commanded: the motion controller's torque of this cycle (N·m), (n,).
        links: the observer's model, its serial chain (:mod:`hybrid_env.control.rigid_body`).
        frame: its TCP frame and gravity (:mod:`hybrid_env.control.rigid_body`).
        observer: the observer's joint damping (N·m·s/rad), integral, estimate ``τ_ext``,
            momentum at the start, momentum rate, each (n,); the last four updated.
        jacobian: the observer's stored TCP Jacobian (6, n), overwritten at ``q``.
        mass: the observer's stored mass matrix (n, n), overwritten with the symmetric ``M(q)``.
        monitors: the lower and upper axis-range limits (rad), speed limits (rad/s), torque
            limits (N·m), external-torque thresholds (N·m) and the last cycle's velocities
            (rad/s, updated), each (n,).
        at_torque: time each joint has been at its torque limit (s), (n,), updated.
        scalars: the observer's gain (1/s), the period (s), the STOP 1 deceleration
            (rad/s²), the velocity lookahead (s), the TCP speed limit (m/s), the torque
            duration (s).
        check: whether to run the monitors (False once stopped: the estimate only).

    Returns:
        The monitor's code, the joint (−1: the TCP), the value and the limit; code 0 if none.
    """
    n = q.shape[0]
    scratch = (np.empty((n, 6)), np.empty((n, 13)))
    terms = (np.empty(3), np.empty((3, 3)), jacobian, np.empty(n), mass)
    coriolis_t_qd = np.empty(n)
    gravity = np.empty(n)
    model_terms(q, qd, links, frame, True, scratch, terms, coriolis_t_qd)
    bias_forces(np.zeros(n), scratch[0], scratch[1], frame[13:16], gravity, np.empty(n))
    return safety_update(
        q,
        qd,
        applied,
        commanded,
        observer,
        (jacobian, mass, coriolis_t_qd, gravity),
        monitors,
        at_torque,
        scalars,
        check,
    )


@_jit
def safety_update(
    q: np.ndarray,
    qd: np.ndarray,
    applied: np.ndarray,
    commanded: np.ndarray,
    observer: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    terms: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    monitors: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    at_torque: np.ndarray,
    scalars: tuple[float, float, float, float, float, float],
    check: bool,
) -> tuple[int, int, float, float]:
    """:func:`safety_cycle` after the model's terms: the observer's update and the monitors.

    Args:
        q: joint positions (rad), (n,).
        qd: joint velocities (rad/s), (n,).
        applied: the torque applied over the cycle that led to this state (N·m), (n,).
        commanded: the motion controller's torque of this cycle (N·m), (n,).
        observer: as for :func:`safety_cycle` (the last four updated).
        terms: at ``q``, ``qd``: the TCP Jacobian (6, n), the symmetric ``M(q)``,
            ``C(q, q̇)ᵀ q̇`` (N·m) and ``g(q)`` (N·m).
        monitors: as for :func:`safety_cycle` (the last velocities updated).
        at_torque: time each joint has been at its torque limit (s), (n,), updated.
        scalars: as for :func:`safety_cycle`.
        check: whether to run the monitors (False once stopped: the estimate only).

    Returns:
        The monitor's code, the joint (−1: the TCP), the value and the limit; code 0 if none.
    """
    damping, integral, tau_ext, momentum0, rate = observer
    jacobian, mass, coriolis_t_qd, gravity = terms
    lower, upper, speed_limit, torque_limit, external_limit, qd_last = monitors
    gain, dt, deceleration, lookahead, tcp_limit, torque_duration = scalars
    n = q.shape[0]

    for i in range(n):
        integral[i] += (applied[i] + rate[i] + tau_ext[i]) * dt
    for j in range(n):
        rate[j] = coriolis_t_qd[j] - gravity[j] - damping[j] * qd[j]
    for i in range(n):
        total = 0.0
        for j in range(n):
            total += mass[i, j] * qd[j]
        tau_ext[i] = gain * (total - momentum0[i] - integral[i])
    if not check:
        return MONITOR_NONE, 0, 0.0, 0.0

    worst, worst_joint, worst_rest = -math.inf, 0, 0.0
    for i in range(n):
        rest = q[i] + qd[i] * abs(qd[i]) / (2.0 * deceleration)
        over = max(rest - upper[i], lower[i] - rest)
        if over > worst:
            worst, worst_joint, worst_rest = over, i, rest
    if worst >= 0.0:
        i = worst_joint
        limit = upper[i] if worst_rest > upper[i] else lower[i]
        return MONITOR_AXIS_RANGE, i, worst_rest, limit

    triggered = False
    worst, worst_joint, worst_speed = -math.inf, 0, 0.0
    for i in range(n):
        ahead = qd[i] + (qd[i] - qd_last[i]) * (lookahead / dt)
        speed = max(abs(qd[i]), abs(ahead))
        triggered |= speed >= speed_limit[i]
        ratio = speed / speed_limit[i]
        if ratio > worst:
            worst, worst_joint, worst_speed = ratio, i, speed
        qd_last[i] = qd[i]
    if triggered:
        return MONITOR_AXIS_VELOCITY, worst_joint, worst_speed, speed_limit[worst_joint]

    squared = 0.0
    for r in range(3):
        velocity = 0.0
        for j in range(n):
            velocity += jacobian[r, j] * qd[j]
        squared += velocity * velocity
    tcp = math.sqrt(squared)
    if tcp >= tcp_limit:
        return MONITOR_CARTESIAN_VELOCITY, -1, tcp, tcp_limit

    longest, longest_joint = -math.inf, 0
    for i in range(n):
        at_torque[i] = at_torque[i] + dt if abs(commanded[i]) >= torque_limit[i] else 0.0
        if at_torque[i] > longest:
            longest, longest_joint = at_torque[i], i
    if longest >= torque_duration:
        i = longest_joint
        return MONITOR_AXIS_TORQUE, i, abs(commanded[i]), torque_limit[i]

    triggered = False
    worst, worst_joint = -math.inf, 0
    for i in range(n):
        external = abs(tau_ext[i])
        triggered |= external >= external_limit[i]
        ratio = external / external_limit[i]
        if ratio > worst:
            worst, worst_joint = ratio, i
    if triggered:
        i = worst_joint
        return MONITOR_COLLISION, i, abs(tau_ext[i]), external_limit[i]
    return MONITOR_NONE, 0, 0.0, 0.0


_VECTOR = "float64[::1]"
_MATRIX = "float64[:, :]"
SIGNATURE = (
    f"Tuple((int64, int64, float64, float64))({_VECTOR}, {_VECTOR}, {_VECTOR}, {_VECTOR}, "
    f"float64[:, ::1], {_VECTOR}, UniTuple({_VECTOR}, 5), {_MATRIX}, "
    f"{_MATRIX}, UniTuple({_VECTOR}, 6), {_VECTOR}, UniTuple(float64, 6), boolean)"
)
"""The kernel's one signature: C-contiguous vectors, matrices of any layout."""


@functools.cache
def safety_kernel() -> numba.core.registry.CPUDispatcher:
    """The compiled :func:`safety_cycle`, loaded from the kernel cache or compiled once
    (:func:`hybrid_env.control.kernel_cache.compile_kernel`)."""
    return compile_kernel(safety_cycle, SIGNATURE)
