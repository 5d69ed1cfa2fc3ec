"""Joint-space motion planning with OMPL, checked densely and time-parameterised.

A query runs these stages:

1. validation: start and goal within the joint limits, then collision free according to the
   caller's validity checker with no margin;
2. search: the OMPL planner (RRTConnect, BIT* or PRM*) over a
   :class:`ompl.base.RealVectorStateSpace` bounded by the joint limits, checking states with the
   checker at ``planning_margin`` and edges at ``edge_resolution``, until the first exact
   solution or the time-out;
3. simplification: OMPL's path simplifier (shortcuts, vertex reduction, smoothing), with the same
   inflated checker;
4. interpolation: the simplified path is resampled so that no joint moves more than
   ``interpolation_step`` between waypoints, then time-parameterised
   (:func:`~skills.planning.timing.time_parameterise`);
5. dense re-check: both the interpolated waypoint path and the timed trajectory's spline are
   sampled at ``dense_check_step`` (largest joint change between samples, rad) and every sample
   is checked with the real, uninflated checker (``margin=0``,
   :mod:`skills.planning.dense_check`).

The settings of a query are :class:`~skills.planning.settings.PlannerSettings`, the checker
protocols :mod:`skills.planning.checkers`.

Inflated margins may make a start or goal that sits close to an obstacle (a pre-grasp pose) look
invalid. Such a query is planned with margin 0 instead, and the result says so.

Reproducibility: OMPL draws from one process-wide generator; :func:`seed_ompl` seeds it. It must
be called once, before any planner is created in the process. The same sequence of queries then
gives the same paths (wall-clock time-outs aside).

OMPL objects alive at interpreter exit print leak warnings, so every OMPL object belongs to a
:class:`JointSpacePlanner` and is released by :meth:`JointSpacePlanner.close` (or by leaving its
``with`` block).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from skills.planning.checkers import (
    CheckerProtocolError,
    MarginValidityChecker,
    ValidityChecker,
    accepts_margin,
)
from skills.planning.dense_check import densify, first_collision
from skills.planning.result import (
    JointVectorError,
    PlanningError,
    PlanResult,
    PlanStatus,
    PlanTimings,
    SettingsError,
    as_joint_vector,
)
from skills.planning.settings import PLANNER_NAMES, PlannerSettings
from skills.planning.timing import TimedPath, time_parameterise

_PLANNER_CLASSES: dict[str, Callable[[ob.SpaceInformation], ob.Planner]] = {
    name: getattr(og, name) for name in PLANNER_NAMES
}


def seed_ompl(seed: int) -> None:
    """Seed OMPL's process-wide random number generator (``ompl.util.RNG.setSeed``).

    Call it once, before the first planner of the process is created; later calls make OMPL
    print an error and do not guarantee deterministic sampling.
    """
    ou.RNG.setSeed(int(seed))


class JointSpacePlanner:
    """Plans collision-free, timed joint motions between two configurations.

    Args:
        lower: lower joint limits (rad), the state-space bounds.
        upper: upper joint limits (rad).
        velocity_limits: joint velocity limits (rad/s) of the robot model; the trajectory uses
            ``settings.timing.velocity_scale`` times these.
        is_valid: the validity checker, a :class:`ValidityChecker` or, to plan with a margin, a
            :class:`MarginValidityChecker`.
        settings: default settings of :meth:`plan`.

    Raises:
        JointVectorError: limits of different lengths, not finite, or ``lower > upper``.
        SettingsError: ``settings.edge_resolution`` not below the joint space's extent (the
            Euclidean distance between the limit corners).
        CheckerProtocolError: ``settings.planning_margin > 0`` with a checker without ``margin``.

    The planner lowers OMPL's process-wide log level to warnings when it is more verbose.
    """

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        velocity_limits: np.ndarray,
        is_valid: ValidityChecker | MarginValidityChecker,
        settings: PlannerSettings | None = None,
    ) -> None:
        self._lower = as_joint_vector(lower, np.size(lower), "lower")
        self._upper = as_joint_vector(upper, self._lower.shape[0], "upper")
        if np.any(self._lower > self._upper):
            raise JointVectorError("lower joint limits exceed upper ones")
        self._velocity = as_joint_vector(velocity_limits, self.dof, "velocity_limits")
        self._is_valid = is_valid
        self._margin_aware = accepts_margin(is_valid)
        self.settings = settings or PlannerSettings()
        if ou.getLogLevel().value < ou.LOG_WARN.value:
            ou.setLogLevel(ou.LOG_WARN)
        self._space: ob.RealVectorStateSpace | None = ob.RealVectorStateSpace(self.dof)
        bounds = ob.RealVectorBounds(self.dof)
        for i in range(self.dof):
            bounds.setLow(i, float(self._lower[i]))
            bounds.setHigh(i, float(self._upper[i]))
        self._space.setBounds(bounds)
        self._check_settings(self.settings)

    @property
    def dof(self) -> int:
        """The number of joints."""
        return int(self._lower.shape[0])

    def close(self) -> None:
        """Release the OMPL objects; the planner cannot plan afterwards."""
        self._space = None

    def __enter__(self) -> JointSpacePlanner:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def _check_settings(self, settings: PlannerSettings) -> None:
        extent = float(np.linalg.norm(self._upper - self._lower))
        if settings.edge_resolution >= extent:
            raise SettingsError(
                f"edge_resolution is {settings.edge_resolution} rad, expected below the joint "
                f"space's extent of {extent:.6g} rad"
            )
        if settings.planning_margin > 0.0 and not self._margin_aware:
            raise CheckerProtocolError(
                f"planning_margin is {settings.planning_margin} m but the validity checker "
                "takes no 'margin' keyword (see MarginValidityChecker)"
            )

    def _check(self, q: np.ndarray, margin: float) -> bool:
        if self._margin_aware:
            return bool(self._is_valid(q, margin=margin))
        return bool(self._is_valid(q))

    def _endpoint_failure(
        self, start: np.ndarray, goal: np.ndarray
    ) -> tuple[PlanStatus, str] | None:
        """Why ``start`` or ``goal`` cannot be planned for (limits, then collision), or ``None``."""
        endpoints = (("start", start), ("goal", goal))
        for what, q in endpoints:
            outside = np.flatnonzero((q < self._lower) | (q > self._upper))
            if outside.size:
                joints = ", ".join(str(i) for i in outside)
                reason = f"{what} outside joint limits (joint index {joints}): q = {q.tolist()}"
                return PlanStatus[f"{what.upper()}_OUTSIDE_LIMITS"], reason
        for what, q in endpoints:
            if not self._check(q, 0.0):
                reason = f"{what} in collision: q = {q.tolist()}"
                return PlanStatus[f"{what.upper()}_IN_COLLISION"], reason
        return None

    def plan(
        self, start: np.ndarray, goal: np.ndarray, settings: PlannerSettings | None = None
    ) -> PlanResult:
        """Plan from ``start`` to ``goal``.

        Args:
            start: the start configuration (rad).
            goal: the goal configuration (rad); the returned path ends exactly there.
            settings: this query's settings; defaults to :attr:`settings`.

        Returns:
            A :class:`~skills.planning.result.PlanResult`; ordinary failures are reported in its
            status and reason, never raised.

        Raises:
            JointVectorError: ``start`` or ``goal`` of the wrong shape or not finite.
            SettingsError: ``edge_resolution`` not below the joint space's extent.
            CheckerProtocolError: a planning margin with a checker without ``margin``.
            PlanningError: the planner was closed.
        """
        began = time.perf_counter()
        settings = settings or self.settings
        self._check_settings(settings)
        start = as_joint_vector(start, self.dof, "start")
        goal = as_joint_vector(goal, self.dof, "goal")
        if self._space is None:
            raise PlanningError("the planner is closed")
        durations: dict[str, float] = {}
        margin = settings.planning_margin

        def finish(
            status: PlanStatus,
            reason: str,
            path: np.ndarray | None = None,
            trajectory: TimedPath | None = None,
        ) -> PlanResult:
            return PlanResult(
                status=status,
                reason=reason,
                path=np.empty((0, self.dof)) if path is None else path,
                trajectory=trajectory,
                timings=PlanTimings(**durations, total=time.perf_counter() - began),
                planner=settings.planner,
                planning_margin=margin,
            )

        failure = self._endpoint_failure(start, goal)
        if failure is not None:
            return finish(*failure)
        found = "path found"
        if margin > 0.0 and not (self._check(start, margin) and self._check(goal, margin)):
            found = (
                f"path found with margin 0: the start or goal is closer to an obstacle than the "
                f"planning margin of {margin} m"
            )
            margin = 0.0
        waypoints = self._search(start, goal, settings, margin, durations)
        if waypoints is None:
            return finish(
                PlanStatus.NO_PATH,
                f"no path within the time-out of {settings.time_limit} s "
                f"({settings.planner}, margin {margin} m)",
            )
        path = densify(waypoints, settings.interpolation_step)
        timed_at = time.perf_counter()
        timing = time_parameterise(path, self._velocity, settings.timing)
        durations["time_parameterisation"] = time.perf_counter() - timed_at
        if timing.trajectory is None:
            return finish(PlanStatus.TIMING_FAILED, timing.reason, path)
        checked_at = time.perf_counter()
        collision = first_collision(
            lambda q: self._check(q, 0.0), path, timing.trajectory, settings.dense_check_step
        )
        durations["dense_check"] = time.perf_counter() - checked_at
        if collision is not None:
            return finish(PlanStatus.DENSE_CHECK_FAILED, collision, path)
        return finish(PlanStatus.SUCCESS, found, path, timing.trajectory)

    def _search(
        self,
        start: np.ndarray,
        goal: np.ndarray,
        settings: PlannerSettings,
        margin: float,
        durations: dict[str, float],
    ) -> np.ndarray | None:
        """Search and simplify at ``margin``.

        Returns:
            The simplified waypoints, or ``None`` without an exact solution in the time-out.
        """
        space, dof = self._space, self.dof
        setup = og.SimpleSetup(space)

        def state_valid(state: ob.State) -> bool:
            return self._check(np.fromiter((state[i] for i in range(dof)), float, dof), margin)

        setup.setStateValidityChecker(state_valid)
        info = setup.getSpaceInformation()
        info.setStateValidityCheckingResolution(settings.edge_resolution / space.getMaximumExtent())
        ompl_start, ompl_goal = space.allocState(), space.allocState()
        for i in range(dof):
            ompl_start[i], ompl_goal[i] = float(start[i]), float(goal[i])
        setup.setStartAndGoalStates(ompl_start, ompl_goal)
        objective = ob.PathLengthOptimizationObjective(info)
        objective.setCostThreshold(ob.Cost(math.inf))
        setup.setOptimizationObjective(objective)
        setup.setPlanner(_PLANNER_CLASSES[settings.planner](info))
        setup.setup()
        searched_at = time.perf_counter()
        setup.solve(settings.time_limit)
        durations["planning"] = time.perf_counter() - searched_at
        if not setup.haveExactSolutionPath():
            return None
        simplified_at = time.perf_counter()
        if settings.simplify_time > 0.0:
            setup.simplifySolution(settings.simplify_time)
        durations["simplification"] = time.perf_counter() - simplified_at
        states = setup.getSolutionPath().getStates()
        return np.array([[state[i] for i in range(dof)] for state in states])
