"""The tables and figures of a run: CSV, Markdown, the trajectory plots and the bar charts.

Every file is written atomically next to the JSON output (``OUT.json`` → ``OUT.csv``,
``OUT.md``, ``OUT.trajectory_<robot>_<strategy>.png``, ``OUT.bars_<condition>.png``).
"""

from __future__ import annotations

import csv
import io
import math
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from hybrid_env.evaluation import COLLISION_FORCE, EpisodeRecord
from hybrid_env.scene.contacts import PEAK_FORCE_KEYS
from skills.fileio import atomic_write, atomic_write_text

FIGURE_CELL = ("position_only", "uniform16")
"""(perception, condition) of the cell whose first episode per strategy gets a TCP path plot."""
COLLISION_NOTE = (
    f"collisions: episodes whose peak robot contact force with the environment, a person or "
    f"itself exceeds {COLLISION_FORCE} N; limits: the largest joint speed ÷ its limit, the "
    f"longest stretch of robot–environment force above {COLLISION_FORCE} N (ms), and the "
    f"episodes that broke a limit (a joint above its speed limit, a self-collision, that "
    f"stretch longer than 10 ms) of those audited"
)


def training_text(setup: dict[str, Any]) -> str:
    """The training part of a setup effort as text (empty for the hand-written strategies)."""
    if "training_env_steps" not in setup:
        return ""
    return (
        f" + training: {setup['training_env_steps']} env steps, "
        f"{setup['training_sim_s'] / 3600.0:.2f} simulated h, "
        f"{setup['training_wall_s'] / 60.0:.0f} min"
    )


CSV_FIELDS: tuple[str, ...] = (
    "strategy",
    "robot",
    "robot_model",
    "perception",
    "condition",
    "episodes",
    "successes",
    "success_rate",
    "success_ci95_low",
    "success_ci95_high",
    "position_error_mm_median",
    "position_error_mm_mean",
    "orientation_error_deg_median",
    "orientation_error_deg_mean",
    "duration_s_median",
    "duration_s_mean",
    "path_length_m_median",
    "path_length_m_mean",
    "mean_squared_jerk_m2_s6_median",
    "mean_squared_jerk_m2_s6_mean",
    *(f"{key}_n_{stat}" for key in PEAK_FORCE_KEYS for stat in ("median", "max")),
    "collisions",
    "audited",
    "limit_violations",
    "peak_speed_ratio_max",
    "environment_over_limit_ms_max",
    "compute_per_decision_ms_median",
    "compute_per_decision_ms_mean",
    "setup_configurations",
    "setup_demonstrations",
    "setup_demonstration_duration_s",
    "setup_demonstration_path_length_m",
)


def scheduling_summary(records: Sequence[EpisodeRecord]) -> dict[str, Any]:
    """What the execution backend cost per episode, against the episode's own compute time.

    Args:
        records: episodes with their ``overhead_s`` and ``wait_s`` (those without, or whose
            compute time is not finite, are left out).

    Returns:
        ``episodes`` (counted), ``nodes`` (episodes per node), ``overhead_s_median`` and
        ``_max`` (hand-over to a worker, its start and the result's return, s),
        ``compute_s_median`` (the episodes' own wall-clock time, s), ``overhead_ratio_median``
        and ``_max`` (overhead over compute time, per episode) and ``wait_s_median`` (submit
        to start, the queue included, s); only ``episodes`` and ``nodes`` when none counts.
    """
    timed = [
        r
        for r in records
        if r.overhead_s is not None and r.wait_s is not None and math.isfinite(r.compute_time)
    ]
    summary: dict[str, Any] = {
        "episodes": len(timed),
        "nodes": dict(Counter(r.node or "unknown" for r in timed)),
    }
    if not timed:
        return summary
    overhead = np.array([r.overhead_s for r in timed], dtype=float)
    compute = np.array([r.compute_time for r in timed], dtype=float)
    ratio = overhead / np.maximum(compute, 1e-9)
    return summary | {
        "overhead_s_median": float(np.median(overhead)),
        "overhead_s_max": float(overhead.max()),
        "compute_s_median": float(np.median(compute)),
        "overhead_ratio_median": float(np.median(ratio)),
        "overhead_ratio_max": float(ratio.max()),
        "wait_s_median": float(np.median([r.wait_s for r in timed])),
    }


def _csv_row(cell: dict[str, Any]) -> dict[str, Any]:
    """A cell flattened to the :data:`CSV_FIELDS`."""
    setup = cell["setup"]
    row = {name: cell[name] for name in CSV_FIELDS if name in cell}
    row.update(
        success_ci95_low=cell["success_ci95"][0],
        success_ci95_high=cell["success_ci95"][1],
        setup_configurations=len(setup["configurations"]),
        setup_demonstrations=setup["demonstration_count"],
        setup_demonstration_duration_s=setup["demonstration_duration_s"],
        setup_demonstration_path_length_m=setup["demonstration_path_length_m"],
    )
    return row


def markdown_table(cells: Sequence[dict[str, Any]]) -> str:
    """The cells as a Markdown table (one row per cell)."""
    header = (
        "| strategy | robot | robot model | perception | offsets | assembled (95 % Wilson) "
        "| position error median / mean (mm) | orientation error median (°) | simulated time (s) "
        "| TCP path (m) | mean sq. jerk (m²/s⁶) "
        "| peak force max: environment / block / person / self (N) | collisions "
        "| limits: speed ÷ limit max / env > 150 N max (ms) / broken of audited "
        "| setup: configs / demos (s, m) | compute per decision (ms) |"
    )
    lines = [header, "|" + " --- |" * 16]
    for c in cells:
        low, high = c["success_ci95"]
        max_forces = " / ".join(f"{c[key + '_n_max']:.1f}" for key in PEAK_FORCE_KEYS)
        setup = c["setup"]
        lines.append(
            f"| {c['strategy']} | {c['robot']} | {c['robot_model']} | {c['perception']} "
            f"| {c['condition']} "
            f"| {c['successes']} / {c['episodes']} ({100 * low:.1f}–{100 * high:.1f} %) "
            f"| {c['position_error_mm_median']:.2f} / {c['position_error_mm_mean']:.2f} "
            f"| {c['orientation_error_deg_median']:.2f} | {c['duration_s_median']:.1f} "
            f"| {c['path_length_m_median']:.2f} | {c['mean_squared_jerk_m2_s6_median']:.3g} "
            f"| {max_forces} "
            f"| {c['collisions']} "
            f"| {c['peak_speed_ratio_max']:.2f} / {c['environment_over_limit_ms_max']:.0f} / "
            f"{c['limit_violations']} of {c['audited']} "
            f"| {len(setup['configurations'])} / {setup['demonstration_count']} "
            f"({setup['demonstration_duration_s']:.1f} s, "
            f"{setup['demonstration_path_length_m']:.2f} m){training_text(setup)} "
            f"| {c['compute_per_decision_ms_median']:.1f} |"
        )
    return "\n".join(lines) + "\n"


def write_outputs(
    output: Path, document: dict[str, Any], records: Sequence[EpisodeRecord], figures: bool
) -> list[Path]:
    """Write the CSV, the Markdown table and (if ``figures``) the figures next to ``output``.

    Args:
        output: the JSON output file.
        document: the run's JSON document (its ``cells``, ``notes`` and ``grid``).
        records: the run's episodes; those of :data:`FIGURE_CELL` at the first seed that kept
            their trajectory get a TCP path plot.
        figures: write the PNG figures.

    Returns:
        The paths written.
    """
    cells = document["cells"]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=CSV_FIELDS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(_csv_row(cell) for cell in cells)
    written = [atomic_write_text(output.with_suffix(".csv"), buffer.getvalue())]
    notes = "".join(f"- {note}\n" for note in document["notes"])
    written.append(
        atomic_write_text(output.with_suffix(".md"), markdown_table(cells) + "\n" + notes)
    )
    if not figures:
        return written
    from hybrid_env.options import TrajectoryLog
    from hybrid_env.plots import plot_trajectory

    seeds = document["grid"]["seeds"]
    for record in records:
        if (
            (record.perception, record.condition) == FIGURE_CELL
            and record.seed == seeds[0]
            and record.trajectory is not None
        ):
            log = TrajectoryLog(
                positions=[np.asarray(p) for p in record.trajectory["positions"]],
                kinds=list(record.trajectory["kinds"]),
                quaternions=[np.asarray(q) for q in record.trajectory.get("quaternions", [])],
            )
            robot = (
                record.robot
                if record.robot_model == "ideal"
                else f"{record.robot}_{record.robot_model}"
            )
            name = f"{output.stem}.trajectory_{robot}_{record.strategy}.png"
            title = f"{record.strategy}, {robot}, position only, ±16 cm, seed {record.seed}"
            written.append(plot_trajectory(log, output.with_name(name), title))
    for condition in document["grid"]["conditions"]:
        written.append(bar_chart(output, condition, cells))
    return written


def bar_chart(output: Path, condition: str, cells: Sequence[dict[str, Any]]) -> Path:
    """A PNG of success rate (with Wilson interval) and median orientation error per cell of
    ``condition``: ``OUT.bars_<condition>.png`` next to ``output``; returns its path.

    The error bars reach from the interval's low to its high bound, clipped at zero length
    (a bound a rounding error beyond the rate would make a negative one)."""
    chosen = [cell for cell in cells if cell["condition"] == condition]
    strategies = list(dict.fromkeys(cell["strategy"] for cell in chosen))
    groups = list(
        dict.fromkeys((cell["robot"], cell["robot_model"], cell["perception"]) for cell in chosen)
    )
    figure = Figure(figsize=(10, 4))
    success_axes, orientation_axes = figure.subplots(1, 2)
    width = 0.8 / max(len(strategies), 1)
    x = np.arange(len(groups))
    for index, strategy in enumerate(strategies):
        row = {
            (c["robot"], c["robot_model"], c["perception"]): c
            for c in chosen
            if c["strategy"] == strategy
        }
        rates = np.array([100 * row[g]["success_rate"] for g in groups])
        low = np.array([100 * row[g]["success_ci95"][0] for g in groups])
        high = np.array([100 * row[g]["success_ci95"][1] for g in groups])
        offset = x + (index - (len(strategies) - 1) / 2) * width
        below, above = np.clip(rates - low, 0.0, None), np.clip(high - rates, 0.0, None)
        success_axes.bar(offset, rates, width, yerr=[below, above], capsize=3, label=strategy)
        orientation_axes.bar(
            offset, [row[g]["orientation_error_deg_median"] for g in groups], width, label=strategy
        )
    labels = [f"{robot} ({model})\n{perception}" for robot, model, perception in groups]
    for axes, ylabel in (
        (success_axes, "assembled (%), 95 % Wilson interval"),
        (orientation_axes, "orientation error, median (°)"),
    ):
        axes.set_xticks(x, labels)
        axes.set_ylabel(ylabel)
        axes.legend(fontsize=8)
    success_axes.set_ylim(0, 105)
    figure.suptitle(f"goal offsets: {condition}")
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    path = output.with_name(f"{output.stem}.bars_{condition}.png")
    return atomic_write(path, lambda handle: handle.write(buffer.getvalue()))
