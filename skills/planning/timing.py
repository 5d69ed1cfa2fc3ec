r"""Time-optimal parameterisation of a joint path under velocity and acceleration limits.

The waypoints are joined by a cubic spline :math:`p(s)` over their cumulative Euclidean chord
length :math:`s` (rad), which passes through every waypoint. toppra (time-optimal path
parameterisation by reachability analysis) finds the fastest path velocity :math:`\dot s(s)`
that starts and ends at rest and keeps, at its grid points,

.. math::

    |p'(s)\,\dot s| \le \kappa\,\dot q_{\max}, \qquad
    |p''(s)\,\dot s^2 + p'(s)\,\ddot s| \le \ddot q_{\max},

with :math:`\kappa` the velocity scale. Between grid points :math:`\ddot s` is held constant.
The limits are then checked on a finer sampling and, where the spline bulges between grid
points, the whole trajectory is slowed by the smallest uniform time scale that restores them.
Units: radians, seconds.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint
from toppra.algorithm.algorithm import ParameterizationReturnCode
from toppra.exceptions import ToppraError

from skills.planning.result import SettingsError, as_joint_path, as_joint_vector

_DUPLICATE_DISTANCE = 1e-12
_CHECK_SUBSAMPLES = 10


@dataclass(frozen=True)
class TimingSettings:
    """Limits of the time parameterisation.

    Attributes:
        velocity_scale: fraction of the joint velocity limits the trajectory may use, in (0, 1].
        acceleration_limit: joint acceleration limit (rad/s²), one value for every joint or one
            per joint.
    """

    velocity_scale: float = 0.5
    acceleration_limit: float | Sequence[float] = 2.0

    def __post_init__(self) -> None:
        if not 0.0 < self.velocity_scale <= 1.0:
            raise SettingsError(f"velocity_scale is {self.velocity_scale}, expected in (0, 1]")
        limits = np.asarray(self.acceleration_limit, dtype=float)
        if limits.ndim > 1 or not np.all(np.isfinite(limits)) or not np.all(limits > 0.0):
            raise SettingsError(
                f"acceleration_limit is {self.acceleration_limit!r}, expected a positive number "
                "or one positive number per joint"
            )

    def acceleration_limits(self, dof: int) -> np.ndarray:
        """The per-joint acceleration limits (rad/s²) for ``dof`` joints."""
        limits = np.asarray(self.acceleration_limit, dtype=float)
        if limits.ndim == 0:
            return np.full(dof, float(limits))
        return as_joint_vector(limits, dof, "acceleration_limit")


class TimedPath:
    r"""A joint trajectory :math:`q(t) = p(s(t))` that starts and ends at rest.

    Built by :func:`time_parameterise`. Times are in seconds from the start; before 0 the
    trajectory holds its first waypoint, from :attr:`duration` on it holds the last waypoint
    exactly. Positions are in rad, velocities in rad/s.

    Args:
        path: the geometric spline :math:`p(s)`; ``None`` for a trajectory that stays at ``end``.
        gridpoints: increasing path positions :math:`s_i` (rad).
        path_velocities: :math:`\dot s_i`, zero at both ends and positive in between.
        end: the last waypoint, held exactly from :attr:`duration` on.
        velocity_limits: joint velocity limits (rad/s) the trajectory is slowed to respect.
        acceleration_limits: joint acceleration limits (rad/s²) likewise.
    """

    def __init__(
        self,
        path: toppra.SplineInterpolator | None,
        gridpoints: np.ndarray,
        path_velocities: np.ndarray,
        end: np.ndarray,
        velocity_limits: np.ndarray,
        acceleration_limits: np.ndarray,
    ) -> None:
        self._path = path
        self._s = np.asarray(gridpoints, dtype=float)
        self._v = np.asarray(path_velocities, dtype=float)
        self._end = np.array(end, dtype=float)
        ds = np.diff(self._s)
        self._u = (self._v[1:] ** 2 - self._v[:-1] ** 2) / (2.0 * ds)
        self._t = np.concatenate([[0.0], np.cumsum(2.0 * ds / (self._v[:-1] + self._v[1:]))])
        self._scale = 1.0
        if path is not None:
            self._scale = self._limit_ratio(velocity_limits, acceleration_limits)

    @property
    def duration(self) -> float:
        """The trajectory's duration (s)."""
        return float(self._t[-1] * self._scale)

    @property
    def dof(self) -> int:
        """The number of joints."""
        return int(self._end.shape[0])

    def _path_state(self, nominal_t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Path position, velocity and acceleration at unscaled times (clipped to the ends)."""
        nominal_t = np.clip(nominal_t, 0.0, self._t[-1])
        index = np.clip(np.searchsorted(self._t, nominal_t, side="right") - 1, 0, len(self._u) - 1)
        tau = nominal_t - self._t[index]
        s = self._s[index] + self._v[index] * tau + 0.5 * self._u[index] * tau**2
        return np.minimum(s, self._s[-1]), self._v[index] + self._u[index] * tau, self._u[index]

    def _limit_ratio(self, velocity_limits: np.ndarray, acceleration_limits: np.ndarray) -> float:
        """The time scale (>= 1) that keeps the limits on a sampling finer than the grid."""
        fractions = np.linspace(0.0, 1.0, _CHECK_SUBSAMPLES, endpoint=False)
        segment = np.diff(self._t)
        nominal_t = (self._t[:-1, None] + segment[:, None] * fractions[None, :]).ravel()
        s, sd, sdd = self._path_state(np.append(nominal_t, self._t[-1]))
        first = self._path(s, 1)
        qd = first * sd[:, None]
        qdd = self._path(s, 2) * (sd**2)[:, None] + first * sdd[:, None]
        velocity_ratio = np.max(np.abs(qd) / velocity_limits)
        acceleration_ratio = np.max(np.abs(qdd) / acceleration_limits)
        return float(max(1.0, velocity_ratio, np.sqrt(acceleration_ratio)))

    def sample(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions and velocities at time ``t``.

        Args:
            t: a time (s) or an array of times.

        Returns:
            ``(q, qd)`` in rad and rad/s: shape ``(dof,)`` for a scalar ``t``, else
            ``(len(t), dof)``.
        """
        times = np.atleast_1d(np.asarray(t, dtype=float))
        if self._path is None:
            q = np.tile(self._end, (times.shape[0], 1))
            qd = np.zeros_like(q)
        else:
            s, sd, _ = self._path_state(times / self._scale)
            q = self._path(s)
            qd = self._path(s, 1) * (sd / self._scale)[:, None]
            at_end = times >= self.duration
            q[at_end] = self._end
            qd[at_end] = 0.0
        if np.ndim(t) == 0:
            return q[0], qd[0]
        return q, qd

    def sample_uniform(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sample the trajectory every ``dt`` seconds from 0 until the first time >= the end.

        Args:
            dt: the sampling period (s), e.g. the control period 0.001.

        Returns:
            ``(t, q, qd)``: times (s) ``k * dt``, positions (rad) and velocities (rad/s); the last
            sample is the final waypoint at rest.
        """
        if not dt > 0.0:
            raise SettingsError(f"dt is {dt}, expected > 0")
        count = int(np.ceil(self.duration / dt - 1e-9)) + 1
        times = np.arange(count) * dt
        q, qd = self.sample(times)
        return times, q, qd

    def dense_positions(self, max_step: float) -> np.ndarray:
        """Positions along the whole path, consecutive ones at most ``max_step`` apart per joint.

        Args:
            max_step: the largest change of any joint between consecutive rows (rad).

        Returns:
            ``(M, dof)`` positions (rad) from the first to the last waypoint, in path order.
        """
        if not max_step > 0.0:
            raise SettingsError(f"max_step is {max_step}, expected > 0")
        if self._path is None:
            return self._end[None, :].copy()
        count = int(np.ceil((self._s[-1] - self._s[0]) / max_step)) + 1
        while True:
            positions = self._path(np.linspace(self._s[0], self._s[-1], count))
            positions[-1] = self._end
            if np.max(np.abs(np.diff(positions, axis=0))) <= max_step:
                return positions
            count = 2 * count - 1


@dataclass(frozen=True)
class TimingResult:
    """Outcome of :func:`time_parameterise`.

    Attributes:
        trajectory: the timed path, ``None`` when the parameterisation failed.
        reason: why it failed, empty on success.
    """

    trajectory: TimedPath | None
    reason: str = ""

    @property
    def success(self) -> bool:
        """Whether a trajectory was produced."""
        return self.trajectory is not None


def _distinct(points: np.ndarray) -> np.ndarray:
    """The rows of ``points`` farther than a round-off distance from the previous row kept."""
    kept = [points[0]]
    for point in points[1:]:
        if np.linalg.norm(point - kept[-1]) > _DUPLICATE_DISTANCE:
            kept.append(point)
    return np.array(kept)


def time_parameterise(
    waypoints: np.ndarray,
    velocity_limits: np.ndarray,
    settings: TimingSettings | None = None,
) -> TimingResult:
    """Time-parameterise a joint path so it runs as fast as the scaled limits allow.

    Args:
        waypoints: ``(N, dof)`` joint positions (rad) the trajectory passes through, in order.
            Consecutive duplicates are merged; a single distinct waypoint gives a trajectory of
            duration 0.
        velocity_limits: the joints' velocity limits (rad/s), from the robot model; the
            trajectory uses ``settings.velocity_scale`` times these.
        settings: the scale and acceleration limits; defaults to :class:`TimingSettings`.

    Returns:
        A :class:`TimingResult`; a failure of toppra is reported in it, never raised.

    Raises:
        JointVectorError: ``waypoints`` or ``velocity_limits`` of the wrong shape or not finite.
        SettingsError: a velocity limit that is not positive.
    """
    settings = settings or TimingSettings()
    limits = as_joint_vector(velocity_limits, np.size(velocity_limits), "velocity_limits")
    points = as_joint_path(waypoints, limits.shape[0], "waypoints")
    dof = points.shape[1]
    if not np.all(limits > 0.0):
        raise SettingsError(f"velocity_limits must be positive, got {limits.tolist()}")
    velocity = settings.velocity_scale * limits
    acceleration = settings.acceleration_limits(dof)
    end = points[-1].copy()
    points = _distinct(points)
    if points.shape[0] == 1:
        return TimingResult(
            TimedPath(None, np.array([0.0]), np.array([0.0]), end, velocity, acceleration)
        )
    chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    path = toppra.SplineInterpolator(chord, points)
    constraints = [
        toppra.constraint.JointVelocityConstraint(np.stack([-velocity, velocity], axis=1)),
        toppra.constraint.JointAccelerationConstraint(
            np.stack([-acceleration, acceleration], axis=1)
        ),
    ]
    try:
        instance = toppra.algorithm.TOPPRA(constraints, path)
        instance.compute_parameterization(0.0, 0.0)
    except (ToppraError, ValueError) as exc:
        return TimingResult(None, f"toppra failed: {exc}")
    data = instance.problem_data
    if data.return_code is not ParameterizationReturnCode.Ok:
        return TimingResult(None, f"toppra failed: {data.return_code.value}")
    sd = np.asarray(data.sd_vec, dtype=float)
    if not np.all(np.isfinite(sd)) or np.any(sd[1:-1] <= 0.0):
        return TimingResult(None, "toppra returned a path velocity that is zero or not finite")
    sd[[0, -1]] = 0.0  # the requested rest at both ends, free of round-off
    trajectory = TimedPath(path, data.gridpoints, sd, end, velocity, acceleration)
    return TimingResult(trajectory)
