"""Types shared by the planning modules: their error classes, joint-vector checks, plan outcomes.

Programming errors (wrong shapes, NaN, bad settings) raise a :class:`PlanningError` subclass.
Ordinary failures of a query (start in collision, no path within the time-out, ...) are not
exceptions: they come back as a :class:`PlanResult` whose :class:`PlanStatus` says what happened
and whose ``reason`` says it in words.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from skills.errors import SkillsError

if TYPE_CHECKING:
    from skills.planning.timing import TimedPath


class PlanningError(SkillsError):
    """Base class of the errors raised by :mod:`skills.planning`."""


class JointVectorError(PlanningError, ValueError):
    """A joint vector or joint path of the wrong shape, or with a NaN or infinite entry."""


class SettingsError(PlanningError, ValueError):
    """An out-of-range setting (non-positive time-out, negative margin, ...)."""


def as_joint_vector(values: object, dof: int, what: str) -> np.ndarray:
    """Return ``values`` as a float vector of length ``dof`` with finite entries.

    Args:
        values: anything :func:`numpy.asarray` accepts.
        dof: the expected number of joints.
        what: a name for the message, e.g. ``"start"``.

    Raises:
        JointVectorError: wrong shape or a NaN / infinite entry.
    """
    vector = np.array(values, dtype=float)
    if vector.shape != (dof,):
        raise JointVectorError(f"{what} has shape {vector.shape}, expected ({dof},)")
    if not np.all(np.isfinite(vector)):
        raise JointVectorError(f"{what} has a NaN or infinite entry: {vector.tolist()}")
    return vector


def as_joint_path(values: object, dof: int, what: str) -> np.ndarray:
    """Return ``values`` as a finite ``(N, dof)`` float array with ``N >= 1``.

    Raises:
        JointVectorError: wrong shape, no rows, or a NaN / infinite entry.
    """
    path = np.array(values, dtype=float)
    if path.ndim != 2 or path.shape[1] != dof or path.shape[0] < 1:
        raise JointVectorError(f"{what} has shape {path.shape}, expected (N >= 1, {dof})")
    if not np.all(np.isfinite(path)):
        raise JointVectorError(f"{what} has a NaN or infinite entry")
    return path


class PlanStatus(enum.Enum):
    """Outcome of a planning query."""

    SUCCESS = "success"
    START_OUTSIDE_LIMITS = "start_outside_limits"
    GOAL_OUTSIDE_LIMITS = "goal_outside_limits"
    START_IN_COLLISION = "start_in_collision"
    GOAL_IN_COLLISION = "goal_in_collision"
    NO_PATH = "no_path"
    DENSE_CHECK_FAILED = "dense_check_failed"
    TIMING_FAILED = "timing_failed"


@dataclass(frozen=True)
class PlanTimings:
    """Wall-clock durations of the stages of one query (s); a stage not reached took 0.

    Attributes:
        planning: the OMPL planner's search.
        simplification: OMPL's path simplifier.
        time_parameterisation: interpolation and time-optimal parameterisation (toppra).
        dense_check: the dense re-check of the final path with the uninflated checker.
        total: the whole query, validation included.
    """

    planning: float = 0.0
    simplification: float = 0.0
    time_parameterisation: float = 0.0
    dense_check: float = 0.0
    total: float = 0.0


@dataclass(frozen=True)
class PlanResult:
    """What a planning query produced.

    Attributes:
        status: the outcome.
        reason: the outcome in words, naming the failing configuration where there is one.
        path: ``(N, dof)`` joint waypoints (rad) from the start to the goal, the simplified and
            interpolated geometric path; ``(0, dof)`` when the query failed before a path existed.
        trajectory: the time-parameterised path, ``None`` unless ``status`` is ``SUCCESS``.
        timings: durations of the stages (s).
        planner: the OMPL planner used.
        planning_margin: the clearance (m) the validity checker was asked for while planning;
            ``0`` when the start or goal lacked the requested margin (see
            :class:`~skills.planning.settings.PlannerSettings`).
    """

    status: PlanStatus
    reason: str
    path: np.ndarray
    trajectory: TimedPath | None
    timings: PlanTimings
    planner: str
    planning_margin: float

    @property
    def success(self) -> bool:
        """Whether a collision-checked, timed path was found."""
        return self.status is PlanStatus.SUCCESS
