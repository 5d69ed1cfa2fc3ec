"""Exception classes of the collision checker, and the validation of a clearance margin."""

from __future__ import annotations

import math

import numpy as np

from hybrid_env.errors import HybridEnvError


class CollisionCheckError(HybridEnvError, ValueError):
    """Invalid input to :class:`~hybrid_env.collision.WorkCellChecker`."""


class JointInputError(CollisionCheckError):
    """A joint configuration or path of the wrong shape or with a non-finite value."""


class MarginError(CollisionCheckError):
    """A negative or non-finite clearance margin or step."""


class PoseError(CollisionCheckError):
    """A held-block pose that is not a finite position and a non-zero quaternion."""


class FingerOpeningError(CollisionCheckError):
    """A finger opening outside the finger joint's range."""


def checked_margin(margin: object) -> float:
    """``margin`` (m) as a float if it is a finite real number >= 0.

    Raises:
        MarginError: a bool, a non-number, a non-finite or a negative value.
    """
    if (
        isinstance(margin, bool)
        or not isinstance(margin, int | float | np.floating)
        or not math.isfinite(margin)
        or margin < 0.0
    ):
        raise MarginError(f"margin is {margin!r} m, expected a finite value >= 0")
    return float(margin)
