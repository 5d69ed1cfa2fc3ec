"""Running the robustness sweep: one strategy-benchmark run per point, then its curves.

Each point's episodes go to their own strategy-benchmark output next to the sweep's JSON
(``OUT.json`` → ``OUT.<point>.json`` with its journal ``OUT.<point>.episodes.jsonl``), so an
interrupted sweep resumes where it stopped and a point run before with fewer episodes only runs
the new seeds. The curves are computed from those outputs.
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from benchmarks.compare_strategies.grid import run_grid
from benchmarks.compare_strategies.variations import Variations
from benchmarks.robustness.points import CONDITION, Point
from benchmarks.robustness.report import figure, markdown
from hybrid_env.execution import DEFAULT_BACKEND, BackendSpec
from skills.fileio import atomic_write_text

ROW_FIELDS: tuple[str, ...] = (
    "episodes",
    "successes",
    "success_rate",
    "success_ci95",
    "errors",
    "position_error_mm_median",
    "orientation_error_deg_median",
    "peak_force_environment_n_max",
    "peak_force_block_n_max",
    "peak_force_self_n_max",
    "collisions",
    "audited",
    "limit_violations",
)
"""The figures of a strategy-benchmark cell that a row of the sweep keeps."""


def point_output(output: Path, point: Point) -> Path:
    """Where ``point``'s strategy-benchmark run writes: ``OUT.json`` → ``OUT.<point>.json``."""
    return output.with_name(f"{output.stem}.{point.name}.json")


def run_sweep(
    output: str | os.PathLike[str],
    points: Sequence[Point],
    *,
    robots: Sequence[str],
    strategies: Sequence[str],
    seeds: Sequence[int],
    checkpoint: str | os.PathLike[str] | None = None,
    workers: int | None = 2,
    backend: BackendSpec = DEFAULT_BACKEND,
    progress: bool = True,
    command: Sequence[str] = (),
) -> dict[str, Any]:
    """Run (or resume) every point with those of ``strategies`` that it is run by, then write
    the sweep's JSON, Markdown table and figure. ``checkpoint`` is the policy of
    ``learned_options`` (:func:`run_grid`).

    Returns:
        The JSON document: ``rows`` (one per point, strategy and robot), ``points`` (name,
        group, abscissa, perception, variations, its output, episodes run now, wall time and
        the summed compute time of its episodes), ``episodes_per_point``, ``executed``,
        ``wall_time_s``, ``machine``, ``command``, ``outputs``.

    Raises:
        GridError: a point's run cannot start (see :func:`run_grid`).
        RunInterruptedError: SIGINT or SIGTERM; every finished episode is in its journal.
    """
    output = Path(output)
    start = time.perf_counter()
    rows: list[dict[str, Any]] = []
    ran: list[dict[str, Any]] = []
    for point in points:
        chosen = [s for s in point.strategies if s in strategies]
        if not chosen:
            continue
        path = point_output(output, point)
        document = run_grid(
            path,
            strategies=chosen,
            robots=robots,
            perceptions=(point.perception,),
            conditions=(CONDITION,),
            seeds=seeds,
            checkpoint=checkpoint,
            workers=workers,
            backend=backend,
            progress=progress,
            command=command,
            figures=False,
            **point.variations,
        )
        ran.append(
            {
                "name": point.name,
                "group": point.group,
                "x": point.x,
                "perception": point.perception,
                "variations": Variations.checked(**point.variations).to_json(),
                "output": str(path),
                "executed": document["executed"],
                "wall_time_s": document["wall_time_s"],
                "compute_s": sum(e["compute_time"] for e in document["episodes"]),
            }
        )
        for cell in document["cells"]:
            rows.append(
                {"point": point.name, "group": point.group, "x": point.x}
                | {key: cell[key] for key in ("strategy", "robot", "perception")}
                | {key: cell[key] for key in ROW_FIELDS}
            )
    document = {
        "benchmark": "robustness",
        "condition": CONDITION,
        "episodes_per_point": len(seeds),
        "seeds": [seeds[0], seeds[-1]] if seeds else [],
        "rows": rows,
        "points": ran,
        "executed": sum(p["executed"] for p in ran),
        "wall_time_s": time.perf_counter() - start,
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "cpu_count": os.cpu_count(),
            "workers": workers,
        },
        "command": list(command),
    }
    outputs = [output.with_suffix(".md"), output.with_suffix(".png")]
    atomic_write_text(outputs[0], markdown(document))
    figure(document, outputs[1])
    document["outputs"] = [str(path) for path in outputs]
    atomic_write_text(output, json.dumps(document, indent=2) + "\n")
    return document
