r"""Inverse kinematics of a frame by damped least squares (Levenberg–Marquardt), with Pinocchio.

Each iteration linearises the frame pose at :math:`q` with the frame Jacobian :math:`J` in the
world-aligned frame (rows: linear velocity of the frame origin, angular velocity, both in world
coordinates) and takes the step

.. math::

    \Delta q = J^\top (J J^\top + \lambda I)^{-1} e
             + (I - J^+ J)\, k\, (q_{\text{rest}} - q),
    \qquad \lambda = \lambda_0 + \lVert e \rVert^2,

where :math:`e` stacks the position error :math:`p^* - p` (m) and the rotation error
:math:`\log(R^* R^\top)` (rad, world frame) for a full pose, or the position error alone for a
position-only target. The second term pulls the redundant joints toward a rest configuration
without disturbing the task (:math:`J^+` is the Moore–Penrose pseudo-inverse). A joint at a limit
that the step would push further out is frozen for that iteration (its Jacobian column zeroed)
and the step recomputed, so the clamp does not stall the descent. The step is limited in size
and the result clamped to the joint limits. Quaternions are (w, x, y, z); positions are in metres
in the model's world frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from skills.planning.result import PlanningError, SettingsError, as_joint_vector

_PINV_RCOND = 1e-6


class IKError(PlanningError, ValueError):
    """An invalid IK target (a quaternion of norm 0, a non-finite position) or frame id."""


@dataclass(frozen=True)
class IKSettings:
    """Settings of :class:`IKSolver`.

    Attributes:
        max_iterations: iterations per attempt.
        position_tolerance: converged when the position error is below this (m).
        orientation_tolerance: and, for a full pose, the rotation error below this (rad).
        damping: the constant part :math:`\\lambda_0` of the damping.
        max_step: the largest joint change of one iteration (rad).
        nullspace_gain: the gain :math:`k` of the pull toward the rest configuration.
        restarts: attempts from random configurations after the seed's attempt fails (full-pose
            targets only).
        random_seed: seed of the random restart configurations; every query draws the same
            sequence, so a query's result does not depend on earlier queries.
    """

    max_iterations: int = 200
    position_tolerance: float = 1e-5
    orientation_tolerance: float = 1e-4
    damping: float = 1e-4
    max_step: float = 0.3
    nullspace_gain: float = 0.1
    restarts: int = 4
    random_seed: int = 0

    def __post_init__(self) -> None:
        if self.max_iterations < 1 or self.restarts < 0:
            raise SettingsError("max_iterations must be >= 1 and restarts >= 0")
        positive = ("position_tolerance", "orientation_tolerance", "damping", "max_step")
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise SettingsError(f"{name} is {getattr(self, name)}, expected > 0")
        if self.nullspace_gain < 0.0:
            raise SettingsError(f"nullspace_gain is {self.nullspace_gain}, expected >= 0")


@dataclass(frozen=True)
class IKResult:
    """Outcome of an IK query.

    Attributes:
        q: the joint configuration reached (rad), within the joint limits; the best attempt's
            when the query failed.
        success: whether the tolerances were met.
        position_error: distance (m) from the frame to the target position.
        orientation_error: rotation angle (rad) from the frame's orientation to the target's;
            ``None`` for a position-only target.
        iterations: iterations used, over all attempts.
        reason: the outcome in words.
        position: the frame's world position at ``q`` (m).
        quaternion: the frame's world orientation at ``q`` (w, x, y, z).
    """

    q: np.ndarray
    success: bool
    position_error: float
    orientation_error: float | None
    iterations: int
    reason: str
    position: np.ndarray
    quaternion: np.ndarray


def _quaternion_wxyz(rotation: np.ndarray) -> np.ndarray:
    x, y, z, w = pin.Quaternion(rotation).coeffs()
    return np.array([w, x, y, z]) * (1.0 if w >= 0.0 else -1.0)


def _position(position: np.ndarray) -> np.ndarray:
    values = np.array(position, dtype=float)
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise IKError(f"position must be 3 finite numbers (m), got {values.tolist()}")
    return values


def _rotation(quaternion: np.ndarray) -> np.ndarray:
    values = np.array(quaternion, dtype=float)
    if values.shape != (4,) or not np.all(np.isfinite(values)):
        raise IKError(f"quaternion must be 4 finite numbers (w, x, y, z), got {values.tolist()}")
    norm = float(np.linalg.norm(values))
    if norm < 1e-9:
        raise IKError("quaternion has norm 0")
    w, x, y, z = values / norm
    return pin.Quaternion(w, x, y, z).toRotationMatrix()


@dataclass(frozen=True)
class _Attempt:
    """One descent from one start configuration."""

    q: np.ndarray
    converged: bool
    position_error: float
    orientation_error: float | None
    iterations: int
    position: np.ndarray
    quaternion: np.ndarray

    @property
    def error(self) -> float:
        """Position error (m) plus rotation error (rad), to rank failed attempts."""
        return self.position_error + (self.orientation_error or 0.0)


class IKSolver:
    """Damped least-squares IK for one frame of a Pinocchio model.

    Args:
        model: the kinematic model, in the world frame; its position limits bound the solution.
        frame_id: the frame to place (e.g. the TCP).
        rest: the configuration (rad) the redundant joints are pulled toward for full-pose
            targets; defaults to the middle of the joint limits.
        settings: iteration limits, tolerances and gains.

    Raises:
        IKError: ``frame_id`` is not a frame of ``model``.
        JointVectorError: ``rest`` of the wrong shape or not finite.
    """

    def __init__(
        self,
        model: pin.Model,
        frame_id: int,
        *,
        rest: np.ndarray | None = None,
        settings: IKSettings | None = None,
    ) -> None:
        if not 0 <= frame_id < model.nframes:
            raise IKError(f"frame id {frame_id} is not in the model ({model.nframes} frames)")
        self._model = model
        self._data = model.createData()
        self._frame = frame_id
        self._lower = np.array(model.lowerPositionLimit, dtype=float)
        self._upper = np.array(model.upperPositionLimit, dtype=float)
        middle = 0.5 * (self._lower + self._upper)
        self._rest = middle if rest is None else as_joint_vector(rest, model.nq, "rest")
        self.settings = settings or IKSettings()

    def solve_pose(
        self, position: np.ndarray, quaternion: np.ndarray, seed: np.ndarray
    ) -> IKResult:
        """Place the frame at a full pose.

        The first attempt starts at ``seed``; if it fails, up to ``settings.restarts`` attempts
        start from random configurations within the limits. The best attempt is returned.

        Args:
            position: the target world position (m).
            quaternion: the target world orientation (w, x, y, z); normalised here.
            seed: the first attempt's start configuration (rad).

        Raises:
            IKError: a non-finite position or a quaternion of norm 0.
            JointVectorError: ``seed`` of the wrong shape or not finite.
        """
        target = pin.SE3(_rotation(quaternion), _position(position))
        start = self._start(seed)
        rng = np.random.default_rng(self.settings.random_seed)
        attempts: list[_Attempt] = []
        for attempt in range(self.settings.restarts + 1):
            if attempt:
                start = rng.uniform(self._lower, self._upper)
            attempts.append(self._descend(target, start, self._rest, full_pose=True))
            if attempts[-1].converged:
                break
        best = min(attempts, key=lambda a: (not a.converged, a.error))
        return self._result(best, sum(a.iterations for a in attempts), len(attempts))

    def solve_position(
        self, position: np.ndarray, seed: np.ndarray, *, rest: np.ndarray | None = None
    ) -> IKResult:
        """Place the frame's origin at a position; the orientation is left free.

        Only the three position rows are constrained. Starting from ``seed`` (a "default"
        configuration, e.g. gripper pointing down) with the nullspace pulled toward ``rest``
        (``seed`` unless given), the arm ends in whatever orientation this descent reaches:
        near the seed's when the target is near the seed's position. The reached orientation is
        reported in the result. No random restarts: they would land in arbitrary orientations.
        To hold a fixed default orientation instead, call :meth:`solve_pose` with it.

        Args:
            position: the target world position (m).
            seed: the start configuration (rad).
            rest: the nullspace target (rad); defaults to ``seed``.

        Raises:
            IKError: a non-finite position.
            JointVectorError: ``seed`` or ``rest`` of the wrong shape or not finite.
        """
        target = pin.SE3(np.eye(3), _position(position))
        start = self._start(seed)
        pull = start if rest is None else as_joint_vector(rest, self._model.nq, "rest")
        attempt = self._descend(target, start, pull, full_pose=False)
        return self._result(attempt, attempt.iterations, 1)

    def _start(self, seed: np.ndarray) -> np.ndarray:
        return np.clip(as_joint_vector(seed, self._model.nq, "seed"), self._lower, self._upper)

    def _result(self, best: _Attempt, iterations: int, attempts: int) -> IKResult:
        if best.converged:
            reason = f"converged after {iterations} iterations"
        else:
            angle = best.orientation_error
            orientation = "" if angle is None else f", {angle:.3g} rad"
            reason = (
                f"did not converge in {attempts} attempt(s) of {self.settings.max_iterations} "
                f"iterations: best error {best.position_error:.3g} m{orientation} "
                "(target out of reach or blocked by joint limits)"
            )
        return IKResult(
            q=best.q,
            success=best.converged,
            position_error=best.position_error,
            orientation_error=best.orientation_error,
            iterations=iterations,
            reason=reason,
            position=best.position,
            quaternion=best.quaternion,
        )

    def _step(
        self, jacobian: np.ndarray, error: np.ndarray, damping: float, pull: np.ndarray
    ) -> np.ndarray:
        """The damped least-squares step plus the nullspace pull ``k * pull``."""
        rows = jacobian.shape[0]
        step = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + damping * np.eye(rows), error)
        nullspace = (
            np.eye(jacobian.shape[1]) - np.linalg.pinv(jacobian, rcond=_PINV_RCOND) @ jacobian
        )
        return step + nullspace @ (self.settings.nullspace_gain * pull)

    def _descend(
        self, target: pin.SE3, start: np.ndarray, rest: np.ndarray, *, full_pose: bool
    ) -> _Attempt:
        model, data, frame, settings = self._model, self._data, self._frame, self.settings
        rows = 6 if full_pose else 3
        q = start.copy()
        iteration = 0
        while True:
            pin.computeJointJacobians(model, data, q)
            placement = pin.updateFramePlacement(model, data, frame)
            position_error = target.translation - placement.translation
            rotation_error = pin.log3(target.rotation @ placement.rotation.T)
            distance = float(np.linalg.norm(position_error))
            angle = float(np.linalg.norm(rotation_error))
            converged = distance < settings.position_tolerance and (
                not full_pose or angle < settings.orientation_tolerance
            )
            if converged or iteration == settings.max_iterations:
                return _Attempt(
                    q=q,
                    converged=converged,
                    position_error=distance,
                    orientation_error=angle if full_pose else None,
                    iterations=iteration,
                    position=placement.translation.copy(),
                    quaternion=_quaternion_wxyz(placement.rotation),
                )
            error = np.concatenate([position_error, rotation_error])[:rows]
            jacobian = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:rows]
            damping = settings.damping + float(error @ error)
            step = self._step(jacobian, error, damping, rest - q)
            blocked = ((q <= self._lower) & (step < 0.0)) | ((q >= self._upper) & (step > 0.0))
            if np.any(blocked):
                step = self._step(jacobian * ~blocked, error, damping, (rest - q) * ~blocked)
            largest = float(np.max(np.abs(step)))
            if largest > settings.max_step:
                step *= settings.max_step / largest
            q = np.clip(q + step, self._lower, self._upper)
            iteration += 1
