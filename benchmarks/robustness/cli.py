"""The command line of the robustness sweep (see :mod:`benchmarks.robustness`)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from benchmarks.compare_strategies.grid import ROBOTS
from benchmarks.robustness.points import GROUPS, POINTS, PUBLISHED, SWEPT, select
from benchmarks.robustness.sweep import run_sweep
from hybrid_env.execution import add_backend_arguments, backend_spec
from hybrid_env.strategies import LEARNED_OPTIONS
from hybrid_env.training.checkpoints import policy_checkpoint
from hybrid_env.training.config import OPTIONS_ENV
from skills.arguments import integer, name_list, seed_integer
from skills.cli import make_parser
from skills.file_arguments import output_file

PROG_MODULE = "benchmarks.robustness"
"""The module ``python -m`` runs; its docstring is the help's description."""


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Parse the command line, run the sweep, print its table; return the JSON document.

    Raises:
        GridError: a point's run cannot start.
        RunInterruptedError: SIGINT or SIGTERM (every finished episode journaled).
    """
    parser = make_parser(PROG_MODULE, sys.modules[PROG_MODULE].__doc__)
    parser.add_argument(
        "--json", type=output_file(".json"), required=True, help="the JSON output file"
    )
    parser.add_argument(
        "--points",
        type=name_list(tuple(dict.fromkeys((*GROUPS, *POINTS))), "robustness point"),
        default=list(GROUPS),
        help="comma-separated groups or points (default every group)",
    )
    parser.add_argument(
        "--robots", type=name_list(ROBOTS, "robot"), default=list(ROBOTS), help="comma-separated"
    )
    parser.add_argument(
        "--strategies",
        type=name_list(SWEPT, "strategy"),
        help="comma-separated; each point runs those of its own that are given (default the "
        f"hand-written ones, and {LEARNED_OPTIONS} with --checkpoint)",
    )
    parser.add_argument(
        "--checkpoint",
        type=policy_checkpoint(OPTIONS_ENV),
        help=f"the {LEARNED_OPTIONS} policy (a scripts.train checkpoint .zip)",
    )
    parser.add_argument("--episodes", type=integer(1), default=10, help="seeded episodes per point")
    parser.add_argument("--seeds", type=seed_integer(), default=0, help="first seed")
    add_backend_arguments(parser, workers=True)
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    args = parser.parse_args(argv)
    backend = backend_spec(args)
    command = [sys.executable, "-m", PROG_MODULE]
    command += sys.argv[1:] if argv is None else list(argv)
    document = run_sweep(
        args.json,
        select(args.points),
        robots=args.robots,
        strategies=args.strategies or (SWEPT if args.checkpoint else PUBLISHED),
        seeds=range(args.seeds, args.seeds + args.episodes),
        checkpoint=args.checkpoint,
        workers=args.workers,
        backend=backend,
        progress=not args.no_progress,
        command=command,
    )
    print(Path(document["outputs"][0]).read_text(encoding="utf-8"), end="")
    return document
