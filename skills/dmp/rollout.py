"""The open-loop rollout of a Cartesian DMP: integrate from rest and sample the poses.

:func:`rollout` is the method :meth:`CartesianDMP.rollout
<skills.dmp.cartesian.CartesianDMP.rollout>`. The position error ``g - p`` (m, world frame)
follows :func:`skills.dmp.position.integrate`, the attitude (unit quaternion, w-x-y-z, world
frame) :func:`skills.dmp.orientation.integrate`, both with the semi-implicit Euler step of the
online run (:mod:`skills.dmp.online`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from skills.dmp import orientation
from skills.dmp import position as transformation
from skills.dmp.canonical import check_positive

if TYPE_CHECKING:
    from skills.dmp.cartesian import CartesianDMP

FloatArray = NDArray[np.float64]


def _pose_error(
    goal_position: FloatArray,
    goal_quaternion: FloatArray,
    position: FloatArray,
    quaternion: FloatArray,
) -> FloatArray:
    """The 6-D error ``(g_p - p, 2 log(g_q ⊗ q̄))`` (m, rad) from a pose to a goal pose."""
    return np.concatenate(
        (goal_position - position, orientation.orientation_error(goal_quaternion, quaternion))
    )


def rollout(
    self: CartesianDMP,
    dt: float,
    start_position: ArrayLike | None = None,
    start_quaternion: ArrayLike | None = None,
    goal_position: ArrayLike | None = None,
    goal_quaternion: ArrayLike | None = None,
    tau: float | None = None,
    duration: float | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Integrate open loop from rest with steps of ``dt``.

    Args:
        dt: integration and sampling step (s).
        start_position: start position (3,), m; None: the demonstrated start.
        start_quaternion: start attitude (4,); None: the demonstrated start.
        goal_position: goal position (3,), m; None: the demonstrated goal.
        goal_quaternion: goal attitude (4,); None: the demonstrated goal.
        tau: temporal scaling (s); None: the demonstrated duration. ``2 τ`` runs the same
            path at half the speed.
        duration: how long to integrate (s); None: ``tau``. After a goal change allow
            about ``2 τ`` for the pose to settle within a millimetre.

    Returns:
        ``(times (T,), positions (T, 3), quaternions (T, 4))`` with ``T = round(duration /
        dt) + 1`` samples from ``t = 0``.
    """
    dt = check_positive("dt", dt, "s")
    start_p, start_q, goal_p, goal_q, tau = self._resolve(
        start_position, start_quaternion, goal_position, goal_quaternion, tau
    )
    duration = tau if duration is None else check_positive("duration", duration, "s")
    n_steps = max(1, round(duration / dt))
    times = dt * np.arange(n_steps + 1)
    phase = self._canonical.phase(times[:-1], tau)
    start_error = _pose_error(goal_p, goal_q, start_p, start_q)
    inputs = self._forcing_inputs(self._basis(phase) @ self._weights.T, phase[:, None], start_error)
    errors = transformation.integrate(self._gains, tau, dt, start_error[:3], inputs[:, :3])
    quaternions = orientation.integrate(self._gains, tau, dt, start_q, goal_q, inputs[:, 3:])
    return times, goal_p - errors, quaternions
