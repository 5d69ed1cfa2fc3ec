"""Joint paths on a fine grid: densification and the dense re-check with the real checker.

Discrete edge checks miss thin obstacles. The planner's inflated margin keeps the search away
from them, and :func:`first_collision` makes the result safe: it samples both the interpolated
waypoint path and the timed trajectory's spline so that no joint moves more than a step (rad)
between samples, and checks every sample with the uninflated checker (``margin=0``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import numpy as np

from skills.planning.timing import TimedPath


def densify(waypoints: np.ndarray, max_step: float) -> np.ndarray:
    """Insert evenly spaced points on each straight segment of a joint path.

    Args:
        waypoints: ``(N, dof)`` joint positions (rad).
        max_step: the largest change of any joint between consecutive rows (rad).

    Returns:
        ``(M, dof)`` positions with the original waypoints among them, first and last unchanged.
    """
    points = np.asarray(waypoints, dtype=float)
    rows = [points[:1]]
    for a, b in itertools.pairwise(points):
        count = max(1, math.ceil(float(np.max(np.abs(b - a))) / max_step))
        fractions = np.arange(1, count + 1)[:, None] / count
        segment = a + (b - a) * fractions
        segment[-1] = b
        rows.append(segment)
    return np.concatenate(rows)


def first_collision(
    is_valid: Callable[[np.ndarray], bool], path: np.ndarray, trajectory: TimedPath, step: float
) -> str | None:
    """Check the waypoint path and the trajectory's spline densely.

    Args:
        is_valid: the plain collision check of a configuration (rad), ``margin=0``.
        path: ``(N, dof)`` waypoints (rad).
        trajectory: the timed trajectory through them.
        step: the largest joint change (rad) between samples.

    Returns:
        ``None`` if both are collision free, else the failure in words.
    """
    for what, samples in (
        ("waypoint path", densify(path, step)),
        ("timed trajectory", trajectory.dense_positions(step)),
    ):
        for index, q in enumerate(samples):
            if not is_valid(q):
                fraction = index / max(1, samples.shape[0] - 1)
                return (
                    f"path fails the dense re-check ({step} rad): the {what} collides at "
                    f"{fraction:.0%} of its length, q = {q.tolist()}"
                )
    return None
