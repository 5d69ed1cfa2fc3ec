"""The hybrid strategy at turned assembly sites (and feeders): success counts per yaw.

Seeded episodes of one strategy (default the hybrid) with exact perception, the site (or the
feeder) turned by a fixed yaw in every episode of a row (``place_yaw = [y, y]`` or
``pick_yaw = [y, y]``, see :class:`hybrid_env.envs.assembly.IiwaBlockAssemblyEnv`). Success
is measured from the simulated block pose (within 5 mm and 5° of its slot, released, at rest;
:func:`hybrid_env.strategies.run_episode`). The JSON file lists every episode (seed, success,
block position and orientation error, the tree's reason, wall time) and per yaw the count, the
rate and its Wilson 95 % interval. It is rewritten atomically after every episode, and a run
given the same file goes on where it stopped (episodes already in it are not run again).

Usage::

    python -m benchmarks.site_yaw --json OUT.json [--robot iiwa14] [--strategy hybrid]
        [--target site|feeder] [--yaws 3 10 30 -10] [--seeds 10] [--first-seed 0]
        [--perception exact] [--offset 0] [--workers 1]

Units: yaws in degrees on the command line and in the JSON (``yaw_deg``), errors in mm and
degrees.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from hybrid_env.evaluation.cells import wilson_interval
from hybrid_env.perception.oracle import PERCEPTION_MODES
from hybrid_env.robot import ROBOT_NAMES
from hybrid_env.strategies import STRATEGIES, run_episode
from skills.arguments import finite_float, integer
from skills.cli import CommandFailedError, make_parser, run_main, write_output
from skills.file_arguments import output_file

DEFAULT_YAWS_DEG = (3.0, 10.0, 30.0, -10.0)
"""Site yaws (degrees) of the issue's acceptance test."""
KIND = "site_yaw"
VERSION = 1


def episode(
    strategy: str,
    robot: str,
    perception: str,
    target: str,
    offset: float,
    yaw_deg: float,
    seed: int,
) -> dict[str, Any]:
    """Run one episode with the ``target`` (``"site"`` or ``"feeder"``) turned by ``yaw_deg``
    degrees and the feeder and site moved within ±``offset`` m; its record for the JSON file."""
    yaw = math.radians(yaw_deg)
    turn = {"place_yaw" if target == "site" else "pick_yaw": (yaw, yaw)}
    start = time.perf_counter()
    result = run_episode(
        strategy,
        robot=robot,
        perception=perception,
        seed=seed,
        pick_offset=offset,
        place_offset=offset,
        **turn,
    )
    return {
        "yaw_deg": yaw_deg,
        "seed": seed,
        "success": bool(result.success),
        "position_error_mm": result.position_error * 1e3,
        "orientation_error_deg": math.degrees(result.orientation_error),
        "reason": result.run.reason,
        "simulated_s": result.duration,
        "wall_s": time.perf_counter() - start,
    }


def summary(episodes: list[dict[str, Any]], yaws: list[float]) -> list[dict[str, Any]]:
    """Per yaw: episodes, successes, the rate and its Wilson 95 % interval."""
    rows = []
    for yaw in yaws:
        runs = [e for e in episodes if e["yaw_deg"] == yaw]
        successes = sum(e["success"] for e in runs)
        low, high = wilson_interval(successes, len(runs))
        rows.append(
            {
                "yaw_deg": yaw,
                "episodes": len(runs),
                "successes": successes,
                "rate": successes / len(runs) if runs else math.nan,
                "wilson_95": [low, high],
                "failed_seeds": [e["seed"] for e in runs if not e["success"]],
            }
        )
    return rows


def load_previous(path: Path, settings: dict[str, Any]) -> list[dict[str, Any]]:
    """The episodes of an earlier run with the same settings stored at ``path`` (none if the
    file does not exist).

    Raises:
        CommandFailedError: the file is not this benchmark's, or was run with other settings.
    """
    if not path.exists():
        return []
    try:
        stored = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise CommandFailedError(f"{path}: cannot resume from it: {error}") from error
    if stored.get("kind") != KIND or stored.get("settings") != settings:
        raise CommandFailedError(
            f"{path} holds another run (kind {stored.get('kind')!r}, settings "
            f"{stored.get('settings')!r}); give a new --json file to start afresh"
        )
    return list(stored["episodes"])


def _parser() -> argparse.ArgumentParser:
    parser = make_parser("benchmarks.site_yaw", __doc__)
    parser.add_argument("--json", type=output_file(".json"), required=True, help="output JSON")
    parser.add_argument("--robot", choices=ROBOT_NAMES, default="iiwa14")
    parser.add_argument("--strategy", choices=STRATEGIES, default="hybrid")
    parser.add_argument("--perception", choices=PERCEPTION_MODES, default="exact")
    parser.add_argument("--target", choices=("site", "feeder"), default="site")
    parser.add_argument(
        "--offset",
        type=finite_float(0.0, 0.2, unit="m"),
        default=0.0,
        help="feeder and site offsets: uniform within ±OFFSET m in x and y",
    )
    parser.add_argument(
        "--yaws",
        type=finite_float(-180.0, 180.0, unit="deg"),
        nargs="+",
        default=list(DEFAULT_YAWS_DEG),
        help="yaws (degrees) of the turned target",
    )
    parser.add_argument("--seeds", type=integer(1), default=10, help="episodes per yaw")
    parser.add_argument("--first-seed", type=integer(0), default=0, help="the first seed")
    parser.add_argument("--workers", type=integer(1), default=1, help="processes")
    return parser


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Run the episodes not yet in the JSON file, rewriting it after each; returns the report."""
    args = _parser().parse_args(argv)
    settings = {
        "robot": args.robot,
        "strategy": args.strategy,
        "perception": args.perception,
        "target": args.target,
        "offset_m": args.offset,
    }
    path = Path(args.json)
    episodes = load_previous(path, settings)
    done = {(e["yaw_deg"], e["seed"]) for e in episodes}
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    todo = [(yaw, seed) for seed in seeds for yaw in args.yaws if (yaw, seed) not in done]
    yaws = sorted({*args.yaws, *(e["yaw_deg"] for e in episodes)})

    def report() -> dict[str, Any]:
        return {
            "kind": KIND,
            "version": VERSION,
            "settings": settings,
            "machine": {"python": platform.python_version(), "processor": platform.machine()},
            "summary": summary(episodes, yaws),
            "episodes": sorted(episodes, key=lambda e: (e["yaw_deg"], e["seed"])),
        }

    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        futures = [
            pool.submit(
                episode,
                args.strategy,
                args.robot,
                args.perception,
                args.target,
                args.offset,
                yaw,
                seed,
            )
            for yaw, seed in todo
        ]
        for future in futures:
            record = future.result()
            episodes.append(record)
            write_output(path, json.dumps(report(), indent=2) + "\n")
            print(
                f"yaw {record['yaw_deg']:+.1f} deg seed {record['seed']}: "
                f"{'success' if record['success'] else 'FAILED'} "
                f"({record['position_error_mm']:.1f} mm, {record['orientation_error_deg']:.1f} "
                f"deg; {record['reason']})",
                flush=True,
            )
    final = report()
    write_output(path, json.dumps(final, indent=2) + "\n")
    for row in final["summary"]:
        low, high = row["wilson_95"]
        print(
            f"yaw {row['yaw_deg']:+.1f} deg: {row['successes']}/{row['episodes']} "
            f"(Wilson 95 % {low:.2f}-{high:.2f})"
        )
    return final


if __name__ == "__main__":
    sys.exit(run_main(main))
