"""The points of the robustness sweep: named perception errors and episode variations, each one
run of the strategy benchmark (:func:`benchmarks.compare_strategies.grid.run_grid`).

Every point runs position-only perception (exact for the site yaws, which only a strategy told
the orientation can follow) with the feeder and the site each moved uniformly within ±16 cm:

- ``noise_<mm>``: position-only perception's Gaussian error with that standard deviation (one
  draw per object and episode), 0, 1, 2, 5 and 10 mm: the curve of the published findings, run
  by every strategy;
- ``bias_<axis>``: a 1 cm calibration bias of every perceived position along ±x, ±y or ±z
  (world), run by the hybrid;
- ``patches``: episode k builds Voronoi patch k (N episodes, N block shapes), by the hybrid;
- ``yaw_<deg>``: the assembly site turned by 10°, 20° or 30°, exact perception, by the hybrid.

A group name (``noise``, ``bias``, ``patches``, ``yaw``) stands for all its points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from benchmarks.compare_strategies.errors import GridError
from hybrid_env.strategies import LEARNED_OPTIONS, STRATEGIES

BIAS = 0.01
"""The calibration bias of the bias points (m)."""
CONDITION = "uniform16"
"""The goal-offset condition of every point (``benchmarks.compare_strategies``)."""
PUBLISHED = STRATEGIES
"""The hand-written strategies of the noise curve: planning-only, DMP-only, the robust hybrid
and the hybrid as published (``hybrid_published``)."""
SWEPT = (*PUBLISHED, LEARNED_OPTIONS)
"""Every strategy of the noise curve: :data:`PUBLISHED` and the learned policy over the options
(``learned_options``, with a checkpoint)."""


@dataclass(frozen=True)
class Point:
    """One point of the sweep.

    Attributes:
        name: e.g. ``"noise_5"``.
        group: ``"noise"``, ``"bias"``, ``"patches"`` or ``"yaw"``.
        x: the point's abscissa in its group's figure (mm, the axis index, 0, degrees).
        perception: ``"position_only"`` or ``"exact"``.
        strategies: the strategies that run it.
        variations: :func:`~benchmarks.compare_strategies.grid.run_grid` keyword arguments
            (``perception_bias`` m, ``perception_noise`` m, ``site_yaw`` rad, ``patch_seeds``).
    """

    name: str
    group: str
    x: float
    perception: str
    strategies: tuple[str, ...]
    variations: dict[str, Any] = field(default_factory=dict)


def _points() -> dict[str, Point]:
    points = [
        Point(f"noise_{mm}", "noise", mm, "position_only", SWEPT, {"perception_noise": mm / 1e3})
        for mm in (0, 1, 2, 5, 10)
    ]
    for index, axis in enumerate(("+x", "-x", "+y", "-y", "+z", "-z")):
        bias = [0.0, 0.0, 0.0]
        bias["xyz".index(axis[1])] = BIAS if axis[0] == "+" else -BIAS
        points.append(
            Point(
                f"bias_{axis}",
                "bias",
                index,
                "position_only",
                ("hybrid",),
                {"perception_bias": bias},
            )
        )
    points.append(
        Point("patches", "patches", 0, "position_only", ("hybrid",), {"patch_seeds": True})
    )
    points += [
        Point(f"yaw_{deg}", "yaw", deg, "exact", ("hybrid",), {"site_yaw": math.radians(deg)})
        for deg in (10, 20, 30)
    ]
    return {point.name: point for point in points}


POINTS: dict[str, Point] = _points()
"""Every point by name, in the sweep's order."""
GROUPS: tuple[str, ...] = ("noise", "bias", "patches", "yaw")


def select(names: list[str]) -> list[Point]:
    """The points named (point or group names), in the sweep's order, each once.

    Raises:
        GridError: an unknown name (the message lists the accepted ones).
    """
    unknown = [name for name in names if name not in POINTS and name not in GROUPS]
    if unknown:
        raise GridError(
            f"unknown robustness point {unknown}; accepted: the groups {', '.join(GROUPS)} or "
            f"the points {', '.join(POINTS)}"
        )
    wanted = set(names)
    return [p for p in POINTS.values() if p.name in wanted or p.group in wanted]
