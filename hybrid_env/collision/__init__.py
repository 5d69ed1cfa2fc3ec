"""Collision checking of arm configurations in the work cell, with a clearance margin.

:class:`WorkCellChecker` is the reach planner's validity checker (:mod:`.checker`; which pairs
count and how the margin is applied: :mod:`.model`); :func:`sample_free_configurations` draws
valid configurations over the table (:mod:`.sampling`); :class:`Contact` and :class:`PathCheck`
are what a check reports (:mod:`.results`).
"""

from hybrid_env.collision.checker import WorkCellChecker
from hybrid_env.collision.errors import (
    CollisionCheckError,
    FingerOpeningError,
    JointInputError,
    MarginError,
    PoseError,
)
from hybrid_env.collision.results import Contact, PathCheck
from hybrid_env.collision.sampling import sample_free_configurations

__all__ = [
    "CollisionCheckError",
    "Contact",
    "FingerOpeningError",
    "JointInputError",
    "MarginError",
    "PathCheck",
    "PoseError",
    "WorkCellChecker",
    "sample_free_configurations",
]
