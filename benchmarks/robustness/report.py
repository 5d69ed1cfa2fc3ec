"""The robustness sweep's table and figure, from its rows (see :mod:`.sweep`)."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from benchmarks.robustness.points import GROUPS, POINTS
from skills.fileio import atomic_write

TITLES = {
    "noise": "position-only perception noise (mm, std)",
    "bias": "1 cm calibration bias (world axis)",
    "patches": "a new Voronoi patch per episode",
    "yaw": "assembly site turned (deg), exact perception",
}
"""Each group's panel title (its abscissa)."""
BIAS_AXES = ("+x", "-x", "+y", "-y", "+z", "-z")


def _rate(row: dict[str, Any]) -> str:
    low, high = row["success_ci95"]
    return f"{row['successes']} / {row['episodes']} ({100 * low:.0f}–{100 * high:.0f} %)"


def markdown(document: dict[str, Any]) -> str:
    """The rows as a Markdown table, the sweep's cost beneath."""
    lines = [
        "| point | strategy | robot | perception | assembled (95 % Wilson) | position error "
        "median (mm) | orientation error median (°) | peak force max: environment / block / "
        "self (N) | collisions | broken safety limits of audited |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in document["rows"]:
        forces = " / ".join(
            f"{row[f'peak_force_{k}_n_max']:.1f}" for k in ("environment", "block", "self")
        )
        lines.append(
            f"| {row['point']} | {row['strategy']} | {row['robot']} | {row['perception']} | "
            f"{_rate(row)} | {row['position_error_mm_median']:.1f} | "
            f"{row['orientation_error_deg_median']:.1f} | {forces} | {row['collisions']} | "
            f"{row['limit_violations']} of {row['audited']} |"
        )
    compute = sum(p["compute_s"] for p in document["points"])
    workers = document["machine"]["workers"] or "all CPUs as"
    episodes = sum(row["episodes"] for row in document["rows"])
    lines += [
        "",
        f"- goal offsets {document['condition']}; up to {document['episodes_per_point']} "
        f"seeded episodes per point; {episodes} episodes, {compute / 3600:.2f} h of episode "
        f"compute in all ({document['executed']} run by the last call in "
        f"{document['wall_time_s'] / 60:.1f} min with {workers} workers)",
    ]
    return "\n".join(lines) + "\n"


def figure(document: dict[str, Any], path: Path) -> Path:
    """One panel per group: the success rate (%, 95 % Wilson interval) of every strategy and
    robot at each of the group's points; written atomically as PNG to ``path``."""
    groups = [g for g in GROUPS if any(row["group"] == g for row in document["rows"])]
    fig = Figure(figsize=(5 * max(len(groups), 1), 4))
    axes_list = np.atleast_1d(fig.subplots(1, max(len(groups), 1)))
    for axes, group in zip(axes_list, groups, strict=False):
        rows = [row for row in document["rows"] if row["group"] == group]
        series = sorted({(row["strategy"], row["robot"]) for row in rows})
        for index, (strategy, robot) in enumerate(series):
            mine = sorted(
                (r for r in rows if (r["strategy"], r["robot"]) == (strategy, robot)),
                key=lambda r: r["x"],
            )
            x = np.array([r["x"] for r in mine], dtype=float)
            if group in ("bias", "patches"):
                x = x + (index - (len(series) - 1) / 2) * 0.8 / len(series)
            rate = np.array([100 * r["success_rate"] for r in mine])
            low = np.array([100 * r["success_ci95"][0] for r in mine])
            high = np.array([100 * r["success_ci95"][1] for r in mine])
            errors = [np.clip(rate - low, 0, None), np.clip(high - rate, 0, None)]
            style = "o" if group in ("bias", "patches") else "o-"
            axes.errorbar(x, rate, yerr=errors, fmt=style, capsize=3, label=f"{strategy}, {robot}")
        if group == "bias":
            axes.set_xticks(range(len(BIAS_AXES)), BIAS_AXES)
        elif group == "patches":
            axes.set_xticks([0], ["patch k in episode k"])
        else:
            axes.set_xticks([POINTS[name].x for name in POINTS if POINTS[name].group == group])
        axes.axhline(95.0, color="grey", linestyle=":", linewidth=1)
        axes.set_ylim(-5, 105)
        axes.set_title(TITLES[group], fontsize=10)
        axes.set_ylabel("assembled (%), 95 % Wilson interval")
        axes.legend(fontsize=7, loc="center left")
    fig.suptitle(f"robustness, goal offsets {document['condition']}")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    return atomic_write(path, lambda handle: handle.write(buffer.getvalue()))
