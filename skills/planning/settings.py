"""Settings of a planning query and the names of the planners it can choose.

Units: seconds, metres, radians. The planners themselves are OMPL's
(:mod:`skills.planning.ompl_planner`); this module names them and validates the settings
without importing OMPL.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from skills.planning.result import PlanningError, SettingsError
from skills.planning.timing import TimingSettings

PLANNER_NAMES: tuple[str, ...] = ("RRTConnect", "BITstar", "PRMstar")
"""The OMPL geometric planners a query can use (class names in ``ompl.geometric``)."""


class UnknownPlannerError(PlanningError, ValueError):
    """A planner name that is not one of :data:`PLANNER_NAMES`."""


def planner_name(name: str) -> str:
    """The canonical planner name for ``name``, which may use any case and ``*`` for ``star``.

    Raises:
        UnknownPlannerError: ``name`` is none of :data:`PLANNER_NAMES`; the message lists them.
    """
    key = name.replace("*", "star").lower()
    for canonical in PLANNER_NAMES:
        if canonical.lower() == key:
            return canonical
    raise UnknownPlannerError(
        f"unknown planner {name!r}; accepted values: {', '.join(PLANNER_NAMES)}"
    )


@dataclass(frozen=True)
class PlannerSettings:
    """Settings of a planning query. Units: seconds, metres, radians.

    Attributes:
        planner: ``"RRTConnect"``, ``"BITstar"`` or ``"PRMstar"`` (any case, ``*`` = ``star``).
            BIT* and PRM* stop at their first solution, like RRTConnect.
        time_limit: the search time-out (s); simplification has its own budget.
        planning_margin: clearance (m) asked of the checker while searching and simplifying; a
            value > 0 needs a :class:`MarginValidityChecker`.
        simplify_time: the simplifier's time budget (s).
        edge_resolution: the Euclidean joint-space step (rad) at which OMPL checks edges.
        interpolation_step: the largest joint change (rad) between waypoints of the returned path.
        dense_check_step: the largest joint change (rad) between samples of the dense re-check.
        timing: limits of the time parameterisation.
    """

    planner: str = "RRTConnect"
    time_limit: float = 2.0
    planning_margin: float = 0.0
    simplify_time: float = 0.5
    edge_resolution: float = 0.05
    interpolation_step: float = 0.05
    dense_check_step: float = 0.005
    timing: TimingSettings = field(default_factory=TimingSettings)

    def __post_init__(self) -> None:
        object.__setattr__(self, "planner", planner_name(self.planner))
        positive = ("time_limit", "edge_resolution", "interpolation_step", "dense_check_step")
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise SettingsError(f"{name} is {value}, expected a finite value > 0")
        for name in ("planning_margin", "simplify_time"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise SettingsError(f"{name} is {value}, expected a finite value >= 0")
