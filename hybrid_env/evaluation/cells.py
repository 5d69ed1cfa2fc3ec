"""The figures of a cell of episodes: success rate with its Wilson interval, medians, means.

A cell is a set of episodes run under the same conditions (strategy, robot, perception, goal
offsets); :func:`aggregate` takes their records in JSON form (:meth:`EpisodeRecord.to_json
<hybrid_env.evaluation.records.EpisodeRecord.to_json>`, or any mapping with the fields of
:func:`hybrid_env.evaluation.metrics.episode_metrics`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy.stats import binomtest

from hybrid_env.envs.monitor import ENVIRONMENT_FORCE_LIMIT, IMPACT_TRANSIENT
from hybrid_env.scene.contacts import CONTACT_CATEGORIES, peak_force_key

COLLISION_FORCE = ENVIRONMENT_FORCE_LIMIT
"""Peak robot contact force (N) with the environment, a person or itself above which an
episode counts as a collision (robot–block forces, grasping and pressing blocks into their
slots, do not count)."""
COLLISION_CATEGORIES: tuple[str, ...] = ("environment", "person", "self")
"""The contact categories whose peak force can make a collision."""
TRANSIENT_TOLERANCE = 1e-6
"""Slack (s) on :data:`~hybrid_env.envs.monitor.IMPACT_TRANSIENT`: a stretch summed from 1 ms
steps may exceed 10 ms by rounding."""
CONFIDENCE_LEVEL = 0.95
"""Confidence level of the success rate's Wilson score interval."""


def wilson_interval(
    successes: int, n: int, confidence_level: float = CONFIDENCE_LEVEL
) -> tuple[float, float]:
    """The Wilson score interval of ``successes`` out of ``n`` trials (fractions in [0, 1]).

    Computed by :meth:`scipy.stats.binomtest(successes, n).proportion_ci
    <scipy.stats._result_classes.BinomTestResult.proportion_ci>` (``method="wilson"``), whose
    bounds are exactly 0 for no success and exactly 1 for all; (0, 1) when ``n`` is 0.
    """
    if n == 0:
        return (0.0, 1.0)
    interval = binomtest(successes, n).proportion_ci(
        confidence_level=confidence_level, method="wilson"
    )
    return (float(interval.low), float(interval.high))


def _finite(values: Sequence[float]) -> list[float]:
    """The finite ``values``."""
    return [value for value in values if math.isfinite(value)]


def finite_median(values: Sequence[float]) -> float:
    """Median of the finite ``values`` (NaN for none)."""
    finite = _finite(values)
    return float(np.median(finite)) if finite else math.nan


def median_mean(values: Sequence[float]) -> tuple[float, float]:
    """Median and mean of the finite ``values`` (NaN for none)."""
    finite = _finite(values)
    if not finite:
        return (math.nan, math.nan)
    return (float(np.median(finite)), float(np.mean(finite)))


def limit_violations(record: Mapping[str, Any]) -> list[str] | None:
    """What of issue 16's limits an episode broke: a joint above its speed limit, a
    self-collision, robot–environment force above 150 N for longer than a 10 ms impact
    transient; None for a record without the audit (written before it, or an episode that
    raised)."""
    speed = record.get("peak_speed_ratio", math.nan)
    over = record.get("environment_over_limit", math.nan)
    if not (math.isfinite(speed) and math.isfinite(over)):
        return None
    broken = []
    if speed > 1.0:
        broken.append(f"joint speed {speed:.2f} × its limit")
    if record[peak_force_key("self")] > 0.0:
        broken.append(f"self-collision {record[peak_force_key('self')]:.0f} N")
    if over > IMPACT_TRANSIENT + TRANSIENT_TOLERANCE:
        broken.append(f"environment > {ENVIRONMENT_FORCE_LIMIT:.0f} N for {1e3 * over:.0f} ms")
    return broken


def aggregate(records: Sequence[Mapping[str, Any]], setup: dict[str, Any]) -> dict[str, Any]:
    """The figures of one cell from its episode records (units in the field names).

    Args:
        records: the cell's episodes in JSON form; an episode that raised has an ``error``.
        setup: what the strategy was taught, stored as the cell's ``setup``.

    Returns:
        ``episodes``, ``successes``, ``success_rate``, ``success_ci95`` ([low, high], the
        :data:`CONFIDENCE_LEVEL` Wilson interval), ``errors`` (episodes that raised), the
        median and mean of ``position_error_mm``, ``orientation_error_deg``, ``duration_s``,
        ``path_length_m``, ``mean_squared_jerk_m2_s6``, ``peak_force_<category>_n`` for each
        contact category (environment, block, person, self) and ``compute_per_decision_ms``
        (as ``<name>_median``, ``<name>_mean``), ``peak_force_<category>_n_max``,
        ``collisions`` (episodes with a :data:`COLLISION_CATEGORIES` peak force above
        :data:`COLLISION_FORCE`), the safety audit (``audited``: episodes with it,
        ``limit_violations``: those that broke a limit, :func:`limit_violations`;
        ``peak_speed_ratio_max`` and ``environment_over_limit_ms_max`` over them) and
        ``setup``.
    """
    n = len(records)
    successes = sum(record["success"] for record in records)
    low, high = wilson_interval(successes, n)
    position = [1000.0 * record["position_error"] for record in records]
    orientation = [math.degrees(record["orientation_error"]) for record in records]
    per_decision = [
        1000.0 * record["compute_time"] / max(record["decisions"], 1) for record in records
    ]
    forces = {
        category: [
            record[peak_force_key(category)]
            for record in records
            if math.isfinite(record[peak_force_key(category)])
        ]
        for category in CONTACT_CATEGORIES
    }
    cell: dict[str, Any] = {
        "episodes": n,
        "successes": successes,
        "success_rate": successes / n if n else math.nan,
        "success_ci95": [low, high],
        "errors": sum("error" in record for record in records),
    }
    for name, values in (
        ("position_error_mm", position),
        ("orientation_error_deg", orientation),
        ("duration_s", [record["duration"] for record in records]),
        ("path_length_m", [record["path_length"] for record in records]),
        ("mean_squared_jerk_m2_s6", [record["mean_squared_jerk"] for record in records]),
        *((f"{peak_force_key(c)}_n", values) for c, values in forces.items()),
        ("compute_per_decision_ms", per_decision),
    ):
        cell[f"{name}_median"], cell[f"{name}_mean"] = median_mean(values)
    for category, values in forces.items():
        cell[f"{peak_force_key(category)}_n_max"] = float(max(values)) if values else math.nan
    cell["collisions"] = sum(
        any(record[peak_force_key(c)] > COLLISION_FORCE for c in COLLISION_CATEGORIES)
        for record in records
    )
    audits = [(record, limit_violations(record)) for record in records]
    audited = [(record, broken) for record, broken in audits if broken is not None]
    cell["audited"] = len(audited)
    cell["limit_violations"] = sum(bool(broken) for _, broken in audited)
    cell["peak_speed_ratio_max"] = max(
        (record["peak_speed_ratio"] for record, _ in audited), default=math.nan
    )
    cell["environment_over_limit_ms_max"] = max(
        (1e3 * record["environment_over_limit"] for record, _ in audited), default=math.nan
    )
    cell["setup"] = setup
    return cell
