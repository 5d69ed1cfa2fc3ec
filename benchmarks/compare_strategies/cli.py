"""The command line of the strategy benchmark (see :mod:`benchmarks.compare_strategies`)."""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from typing import Any

from benchmarks.compare_strategies.grid import (
    BENCHMARK_STRATEGIES,
    CONDITIONS,
    DEFAULT_CONDITIONS,
    ROBOTS,
    run_grid,
)
from benchmarks.compare_strategies.report import markdown_table
from benchmarks.compare_strategies.variations import MAX_NOISE
from hybrid_env.evaluation import NO_BIAS
from hybrid_env.execution import add_backend_arguments, backend_spec
from hybrid_env.perception import PERCEPTION_MODES as PERCEPTIONS
from hybrid_env.perception.oracle import ORACLE_MODES
from hybrid_env.robot_model import ROBOT_MODELS
from hybrid_env.strategies import LEARNED_OPTIONS, STRATEGIES
from hybrid_env.training.checkpoints import policy_checkpoint
from hybrid_env.training.config import OPTIONS_ENV
from skills.arguments import finite_float, float_list, integer, name_list, seed_integer
from skills.cli import make_parser
from skills.file_arguments import output_file

QUICK_SKIPPED: tuple[str, ...] = ("dmp_only", "hybrid_published")
"""The strategies ``--quick`` leaves out."""
QUICK_NOTE = (
    "--quick skips dmp_only (its long whole-assembly DMP runs into the tick limit, "
    "about 85 s of compute per episode) and hybrid_published (the hybrid before contact "
    "sensing and recovery, the robustness sweep's baseline)"
)
PROG_MODULE = "benchmarks.compare_strategies"
"""The module ``python -m`` runs; its docstring is the help's description."""
MAX_BLOCKS = 4
"""The most blocks a patch has."""


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Parse the command line, run the grid, print the table; return the JSON document.

    Raises:
        GridError: a grid that cannot run (see :func:`.grid.run_grid`).
    """
    parser = make_parser(PROG_MODULE, sys.modules[PROG_MODULE].__doc__)
    parser.add_argument(
        "--json", type=output_file(".json"), required=True, help="the JSON output file"
    )
    parser.add_argument("--quick", action="store_true", help="small grid (see the module doc)")
    parser.add_argument(
        "--episodes", type=integer(1), help="episodes per cell (default 10, quick 2)"
    )
    parser.add_argument("--seeds", type=seed_integer(), default=0, help="first seed")
    add_backend_arguments(parser, workers=True)
    parser.add_argument(
        "--robots", type=name_list(ROBOTS, "robot"), help="comma-separated (default all)"
    )
    parser.add_argument(
        "--robot-models",
        type=name_list(ROBOT_MODELS, "robot model"),
        default=["ideal"],
        help="comma-separated simulated robots: ideal, realistic (default ideal)",
    )
    parser.add_argument(
        "--strategies",
        type=name_list(BENCHMARK_STRATEGIES, "strategy"),
        help="comma-separated (default all)",
    )
    parser.add_argument(
        "--perceptions",
        type=name_list(PERCEPTIONS, "perception"),
        help="comma-separated (default the oracle ones: exact, position_only; camera and "
        "camera_pose render every look)",
    )
    parser.add_argument(
        "--conditions",
        type=name_list(tuple(CONDITIONS), "condition"),
        help="comma-separated (default all)",
    )
    parser.add_argument("--blocks", type=integer(1, MAX_BLOCKS), default=1, help="blocks per patch")
    parser.add_argument(
        "--checkpoint",
        type=policy_checkpoint(OPTIONS_ENV),
        help=f"the {LEARNED_OPTIONS} policy (a scripts.train checkpoint .zip)",
    )
    parser.add_argument(
        "--bias",
        type=float_list(3, names="X,Y,Z", unit="m"),
        default=NO_BIAS,
        help="perception bias X,Y,Z (m, world) of position-only perception",
    )
    parser.add_argument(
        "--noise",
        type=finite_float(0.0, MAX_NOISE * 1e3, unit="mm"),
        default=0.0,
        help="standard deviation (mm) of position-only perception's error, one draw per "
        "object and episode",
    )
    parser.add_argument(
        "--site-yaw",
        type=finite_float(-180.0, 180.0, unit="deg"),
        default=0.0,
        help="the assembly site turned by this yaw (degrees) in every episode",
    )
    parser.add_argument(
        "--patch-seeds",
        action="store_true",
        help="episode k builds Voronoi patch k (default: patch 0 in every episode)",
    )
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    args = parser.parse_args(argv)
    backend = backend_spec(args)
    notes: list[str] = []
    multi = args.blocks > 1
    if args.quick:
        robots = args.robots or ["iiwa14"]
        conditions: Sequence[str] = args.conditions or ("none", "uniform16")
        strategies = args.strategies or [s for s in STRATEGIES if s not in QUICK_SKIPPED]
        if not set(QUICK_SKIPPED) & set(strategies) and not multi:
            notes.append(QUICK_NOTE)
        episodes = args.episodes or 2
    else:
        robots = args.robots or list(ROBOTS)
        conditions = args.conditions or DEFAULT_CONDITIONS
        strategies = args.strategies or [s for s in STRATEGIES if not multi or s != "dmp_only"]
        episodes = args.episodes or 10
    if args.checkpoint is not None and not args.strategies and not multi:
        strategies = [*strategies, LEARNED_OPTIONS]
    if multi:
        notes.append(f"{args.blocks}-block patches; errors are the worst block's")
    command = [sys.executable, "-m", PROG_MODULE]
    command += sys.argv[1:] if argv is None else list(argv)
    document = run_grid(
        args.json,
        strategies=strategies,
        robots=robots,
        robot_models=args.robot_models,
        perceptions=args.perceptions or ORACLE_MODES,
        conditions=conditions,
        seeds=range(args.seeds, args.seeds + episodes),
        blocks=args.blocks,
        perception_bias=args.bias,
        perception_noise=args.noise * 1e-3,
        site_yaw=math.radians(args.site_yaw),
        patch_seeds=args.patch_seeds,
        checkpoint=args.checkpoint,
        workers=args.workers,
        backend=backend,
        progress=not args.no_progress,
        notes=notes,
        command=command,
    )
    print(markdown_table(document["cells"]))
    for note in document["notes"]:
        print(f"- {note}")
    print(scheduling_line(document["backend"], document["scheduling"]))
    print(
        f"{document['executed']} episodes run in {document['wall_time_s']:.1f} s "
        f"({len(document['episodes'])} in the tables); outputs next to {args.json}"
    )
    return document


def scheduling_line(backend: str, scheduling: dict[str, Any]) -> str:
    """The backend's overhead per episode in one line (see
    :func:`benchmarks.compare_strategies.report.scheduling_summary`)."""
    if "overhead_s_median" not in scheduling:
        return f"backend {backend}: no episode run by this call"
    return (
        f"backend {backend}: overhead per episode median {scheduling['overhead_s_median']:.2f} s "
        f"(max {scheduling['overhead_s_max']:.2f} s) = "
        f"{100 * scheduling['overhead_ratio_median']:.1f} % of its compute time "
        f"(max {100 * scheduling['overhead_ratio_max']:.1f} %); wait before start median "
        f"{scheduling['wait_s_median']:.1f} s; episodes per node {scheduling['nodes']}"
    )
