"""The validity checkers a planner is given: plain collision checks, or with a clearance margin.

A checker gets a joint configuration ``q`` (rad, in the planner's joint order) and tells whether
it is collision free; a :class:`MarginValidityChecker` also takes ``margin``, a clearance in
metres. The planner knows no robot and no simulator: the checker is the caller's (a simulator
or a real robot's collision model implements one).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Protocol

import numpy as np

from skills.planning.result import PlanningError


class CheckerProtocolError(PlanningError, TypeError):
    """A validity checker that lacks the ``margin`` keyword although a margin was requested."""


class ValidityChecker(Protocol):
    """Tells whether a joint configuration is collision free.

    ``q`` holds the joint positions (rad) in the planner's joint order; the result must not
    depend on anything but ``q`` during a query.
    """

    def __call__(self, q: np.ndarray) -> bool:
        """Whether ``q`` (rad) is valid."""
        ...


class MarginValidityChecker(Protocol):
    """A validity checker that can demand clearance.

    ``margin`` is a distance in metres: ``q`` is valid when the robot keeps at least ``margin``
    from the environment (a contact with signed distance < ``margin`` makes ``q`` invalid).
    ``margin=0`` is the plain collision check. Whether self-collision pairs are inflated too is
    the checker's choice; neighbouring links of an arm usually sit closer than a useful margin,
    so applying it to robot-environment pairs only is recommended.
    """

    def __call__(self, q: np.ndarray, *, margin: float = 0.0) -> bool:
        """Whether ``q`` (rad) is valid with clearance ``margin`` (m)."""
        ...


def accepts_margin(checker: Callable[..., bool]) -> bool:
    """Whether ``checker`` takes the keyword ``margin`` (a :class:`MarginValidityChecker`)."""
    try:
        parameters = inspect.signature(checker).parameters.values()
    except (TypeError, ValueError):
        return False
    return any(
        p.kind is inspect.Parameter.VAR_KEYWORD
        or (p.name == "margin" and p.kind is not inspect.Parameter.POSITIONAL_ONLY)
        for p in parameters
    )
