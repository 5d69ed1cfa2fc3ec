"""The safety monitors: each compares what the robot measures with a threshold near a limit.

Every control cycle, in order (the first that triggers gives the stop):

- *axis range monitoring*: the position where a joint would come to rest braking at the STOP 1
  deceleration ``a``, :math:`q + \\dot q |\\dot q| / 2a`, within ``margin`` of a position limit;
- *axis velocity monitoring*: the joint speed extrapolated ``lookahead`` s with the measured
  acceleration (the speed's change over the last cycle), :math:`|\\dot q + \\ddot q\\,t_{la}|`,
  at ``fraction`` of the speed limit — a stop before the limit, not at it;
- *Cartesian velocity monitoring*: the TCP's linear speed at its limit;
- *axis torque monitoring*: a commanded torque at ``fraction`` of its limit for ``duration`` s;
- *collision detection*: an external joint torque estimate (or the TCP force estimate) at its
  threshold.

Only the robot's own measurements and model enter: joint positions and velocities, the
commanded torques and the momentum observer's estimate.
"""

from __future__ import annotations

import math

import numpy as np

from hybrid_env.robot import ARM_JOINTS, JointLimits
from hybrid_env.safety.config import SafetyFile
from hybrid_env.safety.kernel import MONITOR_NAMES
from hybrid_env.safety.observer import MomentumObserver
from hybrid_env.safety.stops import SafetyStop


class Monitors:
    """The monitors of a safety configuration over the robot's limits.

    Args:
        config: the safety configuration.
        limits: the robot's joint limits (from its MJCF).
        dt: the control period (s).
    """

    def __init__(self, config: SafetyFile, limits: JointLimits, dt: float) -> None:
        self._dt = float(dt)
        self._reaction = {
            "axis_range": config.axis_range.reaction,
            "axis_velocity": config.axis_velocity.reaction,
            "cartesian_velocity": config.cartesian_velocity.reaction,
            "axis_torque": config.axis_torque.reaction,
            "collision": config.collision.reaction,
        }
        self._lower = limits.lower + config.axis_range.margin
        self._upper = limits.upper - config.axis_range.margin
        self._deceleration = float(config.stops.deceleration)
        self._speed = config.axis_velocity.fraction * limits.velocity
        self._lookahead = float(config.axis_velocity.lookahead)
        self._tcp_speed = float(config.cartesian_velocity.tcp_speed)
        self._torque = config.axis_torque.fraction * limits.torque
        self._torque_duration = float(config.axis_torque.duration)
        self._external = np.array(config.collision.joint_torque)
        self._force = config.collision.tcp_force
        self._qd_last = np.zeros(len(limits.lower))
        self._at_torque = np.zeros(len(limits.lower))

    @property
    def kernel_arrays(self) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
        """The monitors' own arrays (not copies) for :func:`hybrid_env.safety.kernel.
        safety_cycle`: (lower and upper range limits, speed limits, torque limits,
        external-torque thresholds, last velocities) and the times at the torque limit."""
        return (
            (self._lower, self._upper, self._speed, self._torque, self._external, self._qd_last),
            self._at_torque,
        )

    @property
    def kernel_scalars(self) -> tuple[float, float, float, float]:
        """The STOP 1 deceleration (rad/s²), the velocity lookahead (s), the TCP speed limit
        (m/s) and the torque duration (s)."""
        return self._deceleration, self._lookahead, self._tcp_speed, self._torque_duration

    @property
    def tcp_force(self) -> float | None:
        """The collision threshold on the TCP force estimate (N), or None for none."""
        return self._force

    def stop_from_kernel(
        self,
        code: int,
        joint: int,
        value: float,
        limit: float,
        estimate: MomentumObserver,
        time: float,
    ) -> SafetyStop | None:
        """The stop of a :func:`~hybrid_env.safety.kernel.safety_cycle` result (code 0: none;
        then the TCP-force collision check of :meth:`check`, where configured)."""
        if code:
            monitor, unit = MONITOR_NAMES[code]
            return self._stop(monitor, joint, value, limit, unit, time)
        return self._force_stop(estimate, time)

    def _force_stop(self, estimate: MomentumObserver, time: float) -> SafetyStop | None:
        """The collision stop of the TCP force estimate at its threshold, or None."""
        if self._force is not None:
            force = float(np.linalg.norm(estimate.wrench[:3]))
            if force >= self._force:
                return self._stop("collision", -1, force, self._force, "N", time)
        return None

    def reset(self, qd: np.ndarray) -> None:
        """Start a new episode at the joint velocities ``qd`` (rad/s)."""
        self._qd_last[:] = qd
        self._at_torque[:] = 0.0

    def check(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        tau: np.ndarray,
        estimate: MomentumObserver,
        time: float,
    ) -> SafetyStop | None:
        """The stop the state calls for now, or None.

        Args:
            q: joint positions (rad).
            qd: joint velocities (rad/s).
            tau: the torques the motion controller commanded (N·m).
            estimate: the momentum observer, updated at this state.
            time: simulated time (s).
        """
        rest = q + qd * np.abs(qd) / (2.0 * self._deceleration)
        over = np.maximum(rest - self._upper, self._lower - rest)
        if over.max() >= 0.0:
            i = int(np.argmax(over))
            limit = self._upper[i] if rest[i] > self._upper[i] else self._lower[i]
            return self._stop("axis_range", i, rest[i], limit, "rad", time)
        ahead = qd + (qd - self._qd_last) * (self._lookahead / self._dt)
        speed = np.maximum(np.abs(qd), np.abs(ahead))
        self._qd_last[:] = qd
        if (speed >= self._speed).any():
            i = int(np.argmax(speed / self._speed))
            return self._stop("axis_velocity", i, speed[i], self._speed[i], "rad/s", time)
        velocity = estimate.tcp_twist(qd)[:3]
        tcp = math.sqrt(velocity @ velocity)
        if tcp >= self._tcp_speed:
            return self._stop("cartesian_velocity", -1, tcp, self._tcp_speed, "m/s", time)
        self._at_torque[:] = np.where(np.abs(tau) >= self._torque, self._at_torque + self._dt, 0.0)
        if self._at_torque.max() >= self._torque_duration:
            i = int(np.argmax(self._at_torque))
            return self._stop("axis_torque", i, abs(tau[i]), self._torque[i], "N·m", time)
        external = np.abs(estimate.tau_ext)
        if (external >= self._external).any():
            i = int(np.argmax(external / self._external))
            return self._stop("collision", i, external[i], self._external[i], "N·m", time)
        return self._force_stop(estimate, time)

    def _stop(
        self, monitor: str, joint: int, value: float, limit: float, unit: str, time: float
    ) -> SafetyStop:
        axis = "tcp" if joint < 0 else ARM_JOINTS[joint]
        return SafetyStop(
            monitor, self._reaction[monitor], axis, float(value), float(limit), unit, time
        )
