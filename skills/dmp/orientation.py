"""Orientation part of a Cartesian DMP on unit quaternions, after Ude et al. (2014).

Ude, Nemec, Petrič and Morimoto (2014), "Orientation in Cartesian space dynamic movement
primitives", ICRA. The attitude ``q`` (unit quaternion, w-x-y-z, world frame) and the world-frame
angular velocity ``ω`` (rad/s) follow the law of :mod:`skills.dmp.position` with the error

    e = 2 log(g ⊗ q̄)   (rotation vector from q to the goal attitude g, rad),
    τ² ω̇ = K e - D τ ω + u(x),        q̇ = ½ ω ⊗ q.

The semi-implicit Euler step updates ``ω`` first and then rotates with the new velocity,
``q[k+1] = exp(h ω[k+1] / 2) ⊗ q[k]``, which keeps ``q`` on the unit sphere. The rollout tracks
the remaining rotation ``r = g ⊗ q̄`` instead, ``r[k+1] = r[k] ⊗ exp(-h ω[k+1] / 2)`` (the same
sequence, one product per step fewer), and returns ``q = r̄ ⊗ g``.

The formulation of Koutras & Doulgeri (2019) is not implemented: its advantage, a sensible
generalisation to new goal attitudes, matters for the classic Ijspeert scaling of the forcing
term by ``diag(2 log(g ⊗ q̄₀))``. With the default offset formulation (``HOFFMANN2009``) this
system reaches a changed goal attitude without overshoot
(``tests/skills/dmp/test_cartesian.py``), and a change of the goal *position* leaves the
orientation profile untouched.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from skills import spatial as quat
from skills.dmp.position import Gains

FloatArray = NDArray[np.float64]


def orientation_error(goal: FloatArray, quaternion: FloatArray) -> FloatArray:
    """Rotation vector ``2 log(g ⊗ q̄)`` (rad, world frame) from ``quaternion`` to ``goal``."""
    return quat.rotation_vector(quat.multiply(goal, quat.conjugate(quaternion)))


def advance(quaternion: FloatArray, angular_velocity: FloatArray, dt: float) -> FloatArray:
    """Rotate ``quaternion`` by the world-frame ``angular_velocity`` (rad/s) for ``dt`` (s)."""
    return quat.multiply(quat.exp(0.5 * dt * angular_velocity), quaternion)


def angular_velocities(quaternion: FloatArray, dt: float) -> FloatArray:
    """World-frame angular velocities that :func:`advance` turns into the samples ``quaternion``.

    Args:
        quaternion: sign-continuous unit quaternions of shape (N, 4).
        dt: sampling step (s).

    Returns:
        ``ω`` of shape (N, 3) (rad/s) with ``ω[0] = 0`` and
        ``ω[k] = 2 log(q[k] ⊗ q̄[k-1]) / dt``.
    """
    steps = quat.rotation_vector(quat.multiply(quaternion[1:], quat.conjugate(quaternion[:-1])))
    return np.concatenate((np.zeros((1, 3)), steps / dt))


def integrate(
    gains: Gains,
    tau: float,
    dt: float,
    start_quaternion: FloatArray,
    goal_quaternion: FloatArray,
    inputs: FloatArray,
) -> FloatArray:
    """Roll the orientation system out from rest for ``len(inputs)`` steps of ``dt`` (s).

    The recursion is non-linear and sequential; it runs on tuples of Python floats, which for
    one rollout is several times faster than numpy calls on 4-vectors.

    Args:
        gains: the transformation-system gains.
        tau: temporal scaling ``τ`` (s).
        dt: step ``h`` (s).
        start_quaternion: ``q[0]`` (4,), unit, w-x-y-z.
        goal_quaternion: ``g`` (4,), unit, w-x-y-z.
        inputs: forcing inputs ``u[k]`` for k = 0 .. T-2, shape (T-1, 3).

    Returns:
        Quaternions (T, 4), unit, w-x-y-z.
    """
    keep = 1.0 - dt * gains.damping / tau
    gain_error = dt * gains.stiffness / tau**2
    gain_input = dt / tau**2
    half_step = -0.5 * dt
    rotation_vector, multiply, exp = quat.rotation_vector_tuple, quat.multiply_tuple, quat.exp_tuple

    rw, rx, ry, rz = quat.multiply(goal_quaternion, quat.conjugate(start_quaternion)).tolist()
    remaining = (rw, rx, ry, rz)
    wx = wy = wz = 0.0
    history = [remaining]
    for ux, uy, uz in (gain_input * inputs).tolist():
        ex, ey, ez = rotation_vector(remaining)
        wx = keep * wx + gain_error * ex + ux
        wy = keep * wy + gain_error * ey + uy
        wz = keep * wz + gain_error * ez + uz
        remaining = multiply(remaining, exp((half_step * wx, half_step * wy, half_step * wz)))
        history.append(remaining)
    return quat.multiply(quat.conjugate(np.array(history)), goal_quaternion)
