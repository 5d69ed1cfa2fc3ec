"""The command line of the fault-injection benchmark (see :mod:`benchmarks.safety`)."""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

from benchmarks.safety.report import markdown_table
from benchmarks.safety.scenarios import (
    DMP_ONLY_SEED,
    REALISTIC_QUICK_SEEDS,
    REALISTIC_SEEDS,
    SCENARIOS,
)
from hybrid_env.execution import (
    Outcome,
    StopSignals,
    add_backend_arguments,
    backend_spec,
    interrupted,
    make_backend,
    run_tasks,
)
from hybrid_env.robot import ROBOT_NAMES
from skills.arguments import integer, name_list, seed_integer
from skills.cli import make_parser
from skills.file_arguments import output_file
from skills.fileio import atomic_write_text

PROG_MODULE = "benchmarks.safety"
"""The module ``python -m`` runs; its docstring is the help's description."""
ROBOTS: tuple[str, ...] = ROBOT_NAMES[::-1]
"""The robots, the iiwa 14 first."""
REPEATED = "realistic_hybrid"
"""The scenario that runs several seeds (:data:`~.scenarios.REALISTIC_SEEDS`)."""


def tasks(scenarios: list[str], robots: list[str], seed: int, quick: bool) -> list[dict[str, Any]]:
    """The episodes to run, in the report's order: every scenario on every robot, with seed
    ``seed`` (``dmp_only_seed1``: 1; ``realistic_hybrid``: 3 from ``seed``, 1 with ``quick``)."""
    repeats = REALISTIC_QUICK_SEEDS if quick else REALISTIC_SEEDS
    return [
        {"scenario": scenario, "robot": robot, "seed": s}
        for scenario in SCENARIOS
        if scenario in scenarios
        for robot in robots
        for s in _seeds(scenario, seed, repeats)
    ]


def _seeds(scenario: str, seed: int, repeats: int) -> range:
    """The seeds of ``scenario``: the issue's seed 1 for ``dmp_only_seed1``, ``repeats`` from
    ``seed`` for ``realistic_hybrid``, else ``seed``."""
    if scenario == "dmp_only_seed1":
        return range(DMP_ONLY_SEED, DMP_ONLY_SEED + 1)
    return range(seed, seed + (repeats if scenario == REPEATED else 1))


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Parse the command line, run the scenarios, print the table; return the JSON document."""
    parser = make_parser(PROG_MODULE, sys.modules[PROG_MODULE].__doc__)
    parser.add_argument(
        "--json", type=output_file(".json"), required=True, help="the JSON output file"
    )
    parser.add_argument("--quick", action="store_true", help="iiwa 14 only, one realistic seed")
    parser.add_argument(
        "--robots", type=name_list(ROBOTS, "robot"), help="comma-separated (default all)"
    )
    parser.add_argument(
        "--scenarios",
        type=name_list(tuple(SCENARIOS), "scenario"),
        help="comma-separated (default all)",
    )
    parser.add_argument("--seed", type=seed_integer(), default=0, help="the episodes' seed")
    parser.add_argument("--workers", type=integer(1), help="episodes at a time (default: the CPUs)")
    add_backend_arguments(parser)
    args = parser.parse_args(argv)
    backend = backend_spec(args)
    robots = args.robots or (["iiwa14"] if args.quick else list(ROBOTS))
    todo = tasks(args.scenarios or list(SCENARIOS), robots, args.seed, args.quick)
    command = [sys.executable, "-m", PROG_MODULE, *(sys.argv[1:] if argv is None else argv)]
    rows: list[dict[str, Any]] = []

    def keep(outcome: Outcome) -> None:
        row = outcome.value
        if outcome.error is not None:
            error = f"{type(outcome.error).__name__}: {outcome.error}"
            row = {**outcome.argument, "error": error}
        rows.append(row)

    start = time.perf_counter()
    with StopSignals() as stop, make_backend(backend, args.workers) as pool:
        report = run_tasks(pool, _run, todo, keep, stop)
    order = {tuple(task.values()): k for k, task in enumerate(todo)}
    rows.sort(key=lambda row: order[(row["scenario"], row["robot"], row["seed"])])
    document: dict[str, Any] = {
        "benchmark": "safety",
        "quick": args.quick,
        "rows": rows,
        "missing": len(todo) - len(rows),
        "wall_time_s": time.perf_counter() - start,
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "cpu_count": os.cpu_count(),
            "workers": args.workers,
            "backend": backend.describe(),
        },
        "command": command,
    }
    table = markdown_table(rows)
    output = Path(args.json)
    atomic_write_text(output.with_suffix(".md"), table + "\n")
    atomic_write_text(output, json.dumps(document, indent=2) + "\n")
    if report.signum is not None:
        raise interrupted(stop, f"{len(rows)} of {len(todo)} rows in {output}", command)
    print(table)
    print(f"{len(rows)} runs in {document['wall_time_s']:.1f} s; {output} and the .md")
    return document


def _run(task: dict[str, Any]) -> dict[str, Any]:
    """The worker's task: :func:`benchmarks.safety.scenarios.run_scenario` (imported there)."""
    from benchmarks.safety.scenarios import run_scenario

    return run_scenario(task)
