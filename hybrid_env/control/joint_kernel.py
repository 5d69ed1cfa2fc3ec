"""The joint impedance law as one compiled (numba) kernel per control cycle.

:func:`joint_cycle` does what :meth:`hybrid_env.control.JointImpedanceController.compute` does
after Pinocchio's calls, in the same order: one step of the gain and reference filters,
:math:`τ = b + K(q_{ref} - q) + ζ D (\\dot q_{ref} - \\dot q)` with :math:`D_i = 2\\sqrt{K_i m_i}`
(``"inertia"``, :math:`m_i = 1/(M^{-1})_{ii}`) or :math:`2\\sqrt{K_i}` (``"unit"``), and the
torque-rate limit and saturation of :class:`~hybrid_env.control.filters.TorqueLimiter`, in place
on the controller's own arrays. Compiled once per machine and cached
(:mod:`hybrid_env.control.kernel_cache`).

Units: rad, rad/s, N·m, N·m/rad.
"""

from __future__ import annotations

import functools
import math

import numba
import numpy as np

from hybrid_env.control.kernel_cache import compile_kernel


def joint_cycle(
    q: np.ndarray,
    qd: np.ndarray,
    bias: np.ndarray,
    minv: np.ndarray,
    filtered: tuple[np.ndarray, np.ndarray, np.ndarray],
    limiter: tuple[np.ndarray, np.ndarray, np.ndarray],
    tau: np.ndarray,
    inertia: bool,
) -> None:
    """One cycle of the joint impedance law, in place (see the module documentation).

    Args:
        q: joint positions (rad), (n,).
        qd: joint velocities (rad/s), (n,).
        bias: ``C(q, q̇) q̇ + g(q)`` (N·m), (n,).
        minv: ``M(q)⁻¹`` (n, n), read for the ``"inertia"`` design only.
        filtered: the filter's values (K, ζ, q_ref, q̇_ref, each n; updated), targets and
            factors.
        limiter: the last commanded torque (N·m, updated), the torque limits (N·m) and the rate
            limits (N·m per cycle, ``inf`` for none).
        tau: the torque to command (N·m), (n,), written.
        inertia: the ``"inertia"`` damping design (else ``"unit"``).
    """
    value, target, factor = filtered
    last, torque_limit, rate_limit = limiter
    n = q.shape[0]
    for i in range(value.shape[0]):
        value[i] += (target[i] - value[i]) * factor[i]
    for i in range(n):
        stiffness = value[i]
        scaled = stiffness / minv[i, i] if inertia else stiffness
        damping = 2.0 * math.sqrt(scaled)
        total = bias[i] + stiffness * (value[2 * n + i] - q[i])
        total += value[n + i] * damping * (value[3 * n + i] - qd[i])
        step = min(max(total - last[i], -rate_limit[i]), rate_limit[i])
        last[i] = min(max(last[i] + step, -torque_limit[i]), torque_limit[i])
        tau[i] = last[i]


_VECTOR = "float64[::1]"
SIGNATURE = (
    f"void({_VECTOR}, {_VECTOR}, {_VECTOR}, float64[:, :], UniTuple({_VECTOR}, 3), "
    f"UniTuple({_VECTOR}, 3), {_VECTOR}, boolean)"
)
"""The kernel's one signature: C-contiguous vectors, a matrix of any layout."""


@functools.cache
def joint_kernel() -> numba.core.registry.CPUDispatcher:
    """The compiled :func:`joint_cycle`, loaded from the kernel cache or compiled once."""
    return compile_kernel(joint_cycle, SIGNATURE)
