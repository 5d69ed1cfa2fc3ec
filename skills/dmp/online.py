"""The online run of a Cartesian DMP: its state and the closed-loop step with phase stopping.

:func:`begin` and :func:`step` are the methods :meth:`CartesianDMP.begin
<skills.dmp.cartesian.CartesianDMP.begin>` and :meth:`CartesianDMP.step
<skills.dmp.cartesian.CartesianDMP.step>`. Each step takes the measured pose, slows the phase
when the robot lags the reference (phase stopping,
``τ_eff = τ (1 + k_p |p_actual - p_ref| + k_o ∠(q_actual, q_ref))``) and returns the next
reference pose and velocities. A goal change at run time is ``state.with_goal(...)``.

The step is the semi-implicit Euler step of :func:`skills.dmp.rollout.rollout`; for a constant
``τ`` both agree to rounding error. It runs at every 1 ms physics step of a fine skill, so it
computes on Python floats what the transformation system's array functions
(:mod:`skills.dmp.position`) compute, in their order (the same numbers to the bit, a test says
so); only the basis and the forcing term ``W φ(x)`` stay numpy calls. Units: metres, radians,
seconds; quaternions w-x-y-z; world frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from skills import spatial as quat
from skills.dmp.arguments import (
    check_position,
    check_quaternion,
    position_floats,
    quaternion_floats,
)
from skills.dmp.canonical import DMPError, check_positive
from skills.dmp.position import Formulation

if TYPE_CHECKING:
    from skills.dmp.cartesian import CartesianDMP

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class CartesianDMPState:
    """State of an online Cartesian DMP run (see :meth:`CartesianDMP.step`).

    Attributes:
        time: time since :meth:`CartesianDMP.begin` (s).
        phase: phase ``x`` of the canonical system (1 at the start, decaying to 0).
        position: reference position (3,), m, world frame.
        velocity: reference linear velocity (3,), m/s, world frame.
        quaternion: reference attitude (4,), unit, w-x-y-z, world frame.
        angular_velocity: reference angular velocity (3,), rad/s, world frame.
        start_position: where the run started (3,), m.
        start_quaternion: attitude where the run started (4,).
        goal_position: goal position (3,), m.
        goal_quaternion: goal attitude (4,).
        tau: temporal scaling ``τ`` (s), the duration of the unperturbed movement.
        position_error_gain: phase-stopping gain ``k_p`` (1/m), 0 disables it.
        orientation_error_gain: phase-stopping gain ``k_o`` (1/rad), 0 disables it.
        slowdown: the last step's phase-stopping factor ``τ_eff / τ`` (1 without a lag).
    """

    time: float
    phase: float
    position: FloatArray
    velocity: FloatArray
    quaternion: FloatArray
    angular_velocity: FloatArray
    start_position: FloatArray
    start_quaternion: FloatArray
    goal_position: FloatArray
    goal_quaternion: FloatArray
    tau: float
    position_error_gain: float = 0.0
    orientation_error_gain: float = 0.0
    slowdown: float = 1.0

    def with_goal(
        self, position: ArrayLike | None = None, quaternion: ArrayLike | None = None
    ) -> CartesianDMPState:
        """The same run with a new goal position (m) and/or attitude (w-x-y-z); None keeps it."""
        return replace(
            self,
            goal_position=self.goal_position
            if position is None
            else check_position("goal_position", position),
            goal_quaternion=(
                self.goal_quaternion
                if quaternion is None
                else check_quaternion("goal_quaternion", quaternion)
            ),
        )


def begin(
    self: CartesianDMP,
    start_position: ArrayLike | None = None,
    start_quaternion: ArrayLike | None = None,
    goal_position: ArrayLike | None = None,
    goal_quaternion: ArrayLike | None = None,
    tau: float | None = None,
    *,
    position_error_gain: float = 0.0,
    orientation_error_gain: float = 0.0,
) -> CartesianDMPState:
    """Start an online run at rest (see :meth:`step`).

    Args:
        start_position: start position (3,), m, typically the measured TCP position;
            None: the demonstrated start.
        start_quaternion: start attitude (4,), typically the measured TCP attitude.
        goal_position: goal position (3,), m; None: the demonstrated goal.
        goal_quaternion: goal attitude (4,); None: the demonstrated goal (the learnt one
            when perception gives a position only).
        tau: temporal scaling (s); None: the demonstrated duration.
        position_error_gain: phase-stopping gain ``k_p`` (1/m) >= 0.
        orientation_error_gain: phase-stopping gain ``k_o`` (1/rad) >= 0.

    Returns:
        The state at ``t = 0``.
    """
    start_p, start_q, goal_p, goal_q, tau = self._resolve(
        start_position, start_quaternion, goal_position, goal_quaternion, tau
    )
    gains = {
        "position_error_gain": position_error_gain,
        "orientation_error_gain": orientation_error_gain,
    }
    for name, value in gains.items():
        if not 0.0 <= float(value) < np.inf:
            raise DMPError(f"{name} must be a finite number >= 0, got {value!r}")
    return CartesianDMPState(
        time=0.0,
        phase=1.0,
        position=start_p.copy(),
        velocity=np.zeros(3),
        quaternion=start_q.copy(),
        angular_velocity=np.zeros(3),
        start_position=start_p,
        start_quaternion=start_q,
        goal_position=goal_p,
        goal_quaternion=goal_q,
        tau=tau,
        position_error_gain=float(position_error_gain),
        orientation_error_gain=float(orientation_error_gain),
    )


def step(
    self: CartesianDMP,
    state: CartesianDMPState,
    dt: float,
    actual_position: ArrayLike | None = None,
    actual_quaternion: ArrayLike | None = None,
) -> CartesianDMPState:
    """Advance an online run by one semi-implicit Euler step of ``dt``.

    With phase stopping enabled in :meth:`begin`, the measured pose slows the whole system
    for this step: ``τ_eff = τ (1 + k_p |p_actual - p_ref| + k_o ∠(q_actual, q_ref))``. The
    scaled velocities ``τ_eff v`` are the state that carries over from step to step (as ``z =
    τ ẏ`` in the classic formulation), so the velocities change by the ratio of successive
    ``τ_eff``: a run held back slows at once. (Carrying ``v`` itself over let a reference that
    was descending when the TCP met a contact coast on, with its braking weakened by
    ``1 / τ_eff²``: a held block's DMP went 3 cm below its goal.)

    Args:
        state: the current state (from :meth:`begin` or the previous step).
        dt: step (s), e.g. 0.001 at 1 kHz.
        actual_position: measured position (3,), m; None: no position feedback.
        actual_quaternion: measured attitude (4,); None: no orientation feedback.

    Returns:
        The next state: reference pose and velocities at ``state.time + dt``.
    """
    dt = check_positive("dt", dt, "s")
    reference = quat.quaternion_tuple(state.quaternion)
    goal = quat.quaternion_tuple(state.goal_quaternion)
    px, py, pz = state.position.tolist()
    gx, gy, gz = state.goal_position.tolist()
    slowdown = 1.0
    if actual_position is not None and state.position_error_gain > 0.0:
        ax, ay, az = position_floats("actual_position", actual_position)
        dx, dy, dz = ax - px, ay - py, az - pz
        slowdown += state.position_error_gain * math.sqrt((dx * dx + dy * dy) + dz * dz)
    if actual_quaternion is not None and state.orientation_error_gain > 0.0:
        actual = quaternion_floats("actual_quaternion", actual_quaternion)
        lag_rotation = quat.rotation_vector_tuple(
            quat.multiply_tuple(actual, quat.conjugate_tuple(reference))
        )
        slowdown += state.orientation_error_gain * math.hypot(*lag_rotation)
    tau = state.tau * slowdown
    sx, sy, sz = state.start_position.tolist()
    start_rotation = quat.rotation_vector_tuple(
        quat.multiply_tuple(
            goal, quat.conjugate_tuple(quat.quaternion_tuple(state.start_quaternion))
        )
    )
    rotation = quat.rotation_vector_tuple(
        quat.multiply_tuple(goal, quat.conjugate_tuple(reference))
    )
    start_error = (gx - sx, gy - sy, gz - sz, *start_rotation)
    error = (gx - px, gy - py, gz - pz, *rotation)
    phase = state.phase
    forcing = (self._weights @ self._basis.at(phase)).tolist()
    stiffness, damping = self._gains.stiffness, self._gains.damping
    if self._formulation is Formulation.IJSPEERT2013:
        inputs = [e * f - (0.0 * e) * phase for e, f in zip(start_error, forcing, strict=True)]
    else:
        inputs = [
            (stiffness + 0.0 * e) * f - (stiffness * e) * phase
            for e, f in zip(start_error, forcing, strict=True)
        ]
    ratio = state.slowdown / slowdown
    carried = [v * ratio for v in (*state.velocity.tolist(), *state.angular_velocity.tolist())]
    friction, squared = damping * tau, tau**2
    velocity = [
        v + dt * ((stiffness * e - friction * v + u) / squared)
        for v, e, u in zip(carried, error, inputs, strict=True)
    ]
    vx, vy, vz, wx, wy, wz = velocity
    half = 0.5 * dt
    attitude = quat.multiply_tuple(quat.exp_tuple((half * wx, half * wy, half * wz)), reference)
    norm = math.hypot(*attitude)
    return CartesianDMPState(
        time=state.time + dt,
        phase=phase * self._canonical.decay(dt, tau),
        position=np.array((px + dt * vx, py + dt * vy, pz + dt * vz)),
        velocity=np.array((vx, vy, vz)),
        quaternion=np.array([a / norm for a in attitude]),
        angular_velocity=np.array((wx, wy, wz)),
        start_position=state.start_position,
        start_quaternion=state.start_quaternion,
        goal_position=state.goal_position,
        goal_quaternion=state.goal_quaternion,
        tau=state.tau,
        position_error_gain=state.position_error_gain,
        orientation_error_gain=state.orientation_error_gain,
        slowdown=slowdown,
    )
