"""The fault-injection benchmark's table: one row per scenario and robot, Markdown."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from hybrid_env.scene.contacts import CONTACT_CATEGORIES, peak_force_key

HEADER = (
    "| scenario | robot | seed | peak q̇/limit | peak force N: env / block / person / self "
    "| env > 150 N (ms) | person vs ISO/TS 15066 (N) | stopped | onset → stop (ms) "
    "| success | reason |"
)
"""The table's header row."""


def _number(value: float | None, digits: int = 0) -> str:
    """``value`` with ``digits`` decimals, or ``–`` for None."""
    return "–" if value is None else f"{value:.{digits}f}"


def _person(row: dict[str, Any]) -> str:
    """The robot–person forces beside their limits, e.g. ``transient 168 / 320, quasi-static
    0 / 160 (lower_arm_and_wrist)``; ``–`` without a person."""
    if "person_region" not in row:
        return "–"
    return (
        f"transient {row['person_transient_n']:.0f} / {row['person_transient_limit_n']:.0f}, "
        f"quasi-static {row['person_quasi_static_n']:.0f} / "
        f"{row['person_quasi_static_limit_n']:.0f} ({row['person_region']})"
    )


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
    """The rows (:func:`benchmarks.safety.scenarios.run_scenario`) as a Markdown table; a row
    of an episode that raised shows its error."""
    columns = HEADER.count("|") - 1
    lines = [HEADER, "|" + " --- |" * columns]
    for row in rows:
        if "error" in row:
            lines.append(
                f"| {row['scenario']} | {row['robot']} | {row['seed']} |"
                + " |" * (columns - 4)
                + f" error: {row['error']} |"
            )
            continue
        forces = " / ".join(f"{row[peak_force_key(c)]:.0f}" for c in CONTACT_CATEGORIES)
        success = "–" if row["success"] is None else ("yes" if row["success"] else "no")
        reason = (row["reason"] or "–").replace("|", "/")
        lines.append(
            f"| {row['scenario']} | {row['robot']} | {row['seed']} "
            f"| {row['speed_ratio']:.2f} ({row['speed_joint']}) | {forces} "
            f"| {row['environment_over_150_ms']:.0f} | {_person(row)} | {row['stopped'] or 'no'} "
            f"| {_number(row['onset_to_stop_ms'])} | {success} | {reason} |"
        )
    return "\n".join(lines)
