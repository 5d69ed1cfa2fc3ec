"""Joint-space planning for reach skills: OMPL search, time parameterisation, inverse kinematics.

The planner knows no robot and no simulator: it gets joint limits, velocity limits and a validity
checker (:class:`ValidityChecker` or, to plan with a clearance margin,
:class:`MarginValidityChecker`); inverse kinematics works on a Pinocchio model.
"""

from skills.planning.checkers import (
    CheckerProtocolError,
    MarginValidityChecker,
    ValidityChecker,
)
from skills.planning.dense_check import densify
from skills.planning.ik import IKError, IKResult, IKSettings, IKSolver
from skills.planning.ompl_planner import JointSpacePlanner, seed_ompl
from skills.planning.result import (
    JointVectorError,
    PlanningError,
    PlanResult,
    PlanStatus,
    PlanTimings,
    SettingsError,
)
from skills.planning.settings import (
    PLANNER_NAMES,
    PlannerSettings,
    UnknownPlannerError,
    planner_name,
)
from skills.planning.timing import TimedPath, TimingResult, TimingSettings, time_parameterise

__all__ = [
    "PLANNER_NAMES",
    "CheckerProtocolError",
    "IKError",
    "IKResult",
    "IKSettings",
    "IKSolver",
    "JointSpacePlanner",
    "JointVectorError",
    "MarginValidityChecker",
    "PlanResult",
    "PlanStatus",
    "PlanTimings",
    "PlannerSettings",
    "PlanningError",
    "SettingsError",
    "TimedPath",
    "TimingResult",
    "TimingSettings",
    "UnknownPlannerError",
    "ValidityChecker",
    "densify",
    "planner_name",
    "seed_ompl",
    "time_parameterise",
]
