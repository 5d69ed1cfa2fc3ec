"""Random collision-free arm configurations near the workspace, for planning queries and starts."""

from __future__ import annotations

import numpy as np

from hybrid_env.collision.checker import WorkCellChecker
from hybrid_env.collision.errors import CollisionCheckError, checked_margin
from hybrid_env.scene import TABLE_TOP, TABLE_X, TABLE_Y


def sample_free_configurations(
    checker: WorkCellChecker,
    count: int,
    rng: np.random.Generator,
    *,
    margin: float = 0.0,
    min_tcp_height: float = 0.05,
    max_draws: int = 100_000,
) -> np.ndarray:
    """Draw random arm configurations that are valid and hold the TCP above the table.

    Joint positions are drawn uniformly within the limits and kept when the checker finds them
    valid at ``margin`` and the TCP lies over the table top (inside its x-y extent) at least
    ``min_tcp_height`` above it: configurations "near the workspace", for planning queries and
    episode starts.

    Args:
        checker: the work cell's checker, in the state (blocks, held block) to sample for.
        count: how many configurations to return.
        rng: the random generator; the same seed gives the same configurations.
        margin: clearance (m) each configuration keeps from the environment.
        min_tcp_height: least height (m) of the TCP above the table top.
        max_draws: give up after this many draws.

    Returns:
        ``(count, 7)`` joint positions (rad).

    Raises:
        MarginError: ``margin`` or ``min_tcp_height`` negative or not finite.
        CollisionCheckError: fewer than ``count`` found in ``max_draws`` draws.
    """
    margin = checked_margin(margin)
    checked_margin(min_tcp_height)
    robot = checker.scene.robot
    found: list[np.ndarray] = []
    for _ in range(max_draws):
        if len(found) == count:
            break
        q = rng.uniform(robot.limits.lower, robot.limits.upper)
        if not checker(q, margin=margin):
            continue
        x, y, z = robot.tcp_pose(q)[0]
        over_table = TABLE_X[0] < x < TABLE_X[1] and TABLE_Y[0] < y < TABLE_Y[1]
        if over_table and z >= TABLE_TOP + min_tcp_height:
            found.append(q)
    if len(found) < count:
        raise CollisionCheckError(
            f"found {len(found)} of {count} valid configurations above the table in "
            f"{max_draws} draws (margin {margin} m)"
        )
    return np.array(found).reshape(count, 7)
