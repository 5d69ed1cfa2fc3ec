"""The deterministic part of a strategy-benchmark document: what two runs of the same seeded
episodes must agree on (everything but the wall-clock figures)."""

from __future__ import annotations

from typing import Any

from hybrid_env.evaluation import DETERMINISTIC_FIELDS, episode_key


def deterministic_episodes(document: dict[str, Any]) -> list[tuple[Any, ...]]:
    """The deterministic fields of every episode, in key order."""
    return [
        (episode_key(record), *(record[name] for name in DETERMINISTIC_FIELDS))
        for record in document["episodes"]
    ]


def deterministic_cells(document: dict[str, Any]) -> list[dict[str, Any]]:
    """The cells without the wall-clock figures."""
    return [
        {k: v for k, v in cell.items() if not k.startswith("compute_per_decision")}
        for cell in document["cells"]
    ]
