"""The deterministic part of a strategy-benchmark document: what two runs of the same seeded
episodes must agree on (everything but the wall-clock figures)."""

from __future__ import annotations

from typing import Any

from hybrid_env.evaluation import episode_key

DETERMINISTIC = (
    "success",
    "position_error",
    "orientation_error",
    "duration",
    "path_length",
    "mean_squared_jerk",
    "peak_force_environment",
    "peak_force_block",
    "peak_force_person",
    "peak_force_self",
    "decisions",
)
"""The episode fields that do not depend on the machine or its load."""


def deterministic_episodes(document: dict[str, Any]) -> list[tuple[Any, ...]]:
    """The deterministic fields of every episode, in key order."""
    return [
        (episode_key(record), *(record[name] for name in DETERMINISTIC))
        for record in document["episodes"]
    ]


def deterministic_cells(document: dict[str, Any]) -> list[dict[str, Any]]:
    """The cells without the wall-clock figures."""
    return [
        {k: v for k, v in cell.items() if not k.startswith("compute_per_decision")}
        for cell in document["cells"]
    ]
