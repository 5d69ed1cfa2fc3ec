"""Which patch seeds' blocks the hybrid's reaches can turn the wrist to: joint 7's limits.

For every patch seed (default 0-99) and robot, the block the robot places (the first of the
patch's targets) at the default layout: whether ``reach(grasp)`` and ``reach(assembly)`` turn
joint 7 to the block's designed grasp within its limits
(:func:`hybrid_env.options.configurations.block_configuration`), and which of the block's
grasps the hybrid takes (:func:`hybrid_env.options.configurations.choose_grasp`: the designed
one, else the first alternative three-point grasp both reaches turn to), or why none fits.
No simulation runs: the check is kinematic (the stored configurations, the Jacobian's joint-7
yaw rate, the limits).

Usage: ``python -m benchmarks.grasp_reach --json OUT.json [--seeds 100] [--robots iiwa14 iiwa7]``

The JSON lists per robot the seeds whose designed grasp is out of reach (with the reasons),
the seeds left without any reachable grasp, and per seed the grasp taken, its yaw (degrees)
and how many grasps the block has.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
from typing import Any

from hybrid_env.options import OptionLibrary, default_library_path
from hybrid_env.options.configurations import block_configuration, choose_grasp
from hybrid_env.robot import ROBOT_NAMES
from hybrid_env.scene import build_scene
from skills.arguments import integer
from skills.cli import make_parser, run_main, write_output
from skills.file_arguments import output_file


def seed_record(library: OptionLibrary, robot: str, seed: int) -> dict[str, Any]:
    """The designed grasp's reaches and the grasp taken for patch seed ``seed``."""
    scene = build_scene(robot=robot, block_seed=seed)
    reference_yaw = library.reference.spec.grasp_yaw
    designed = {}
    for name in library.reference.configurations:
        q, reason = block_configuration(library, reference_yaw, scene, 0, name)
        designed[name] = "" if q is not None else reason
    index, reason = choose_grasp(library, reference_yaw, scene, 0)
    block = scene.patch.blocks[scene.patch.targets[0]]
    taken = None if index is None else block.grasps[index]
    return {
        "seed": seed,
        "designed_reachable": not any(designed.values()),
        "designed_failures": {name: text for name, text in designed.items() if text},
        "grasps": len(block.grasps),
        "taken": index,
        "taken_yaw_deg": None if taken is None else math.degrees(taken.yaw),
        "taken_off_centre_mm": None if taken is None else taken.off_centre * 1e3,
        "reason": reason,
    }


def _parser() -> argparse.ArgumentParser:
    parser = make_parser("benchmarks.grasp_reach", __doc__)
    parser.add_argument("--json", type=output_file(".json"), required=True, help="output JSON")
    parser.add_argument("--seeds", type=integer(1), default=100, help="patch seeds 0 .. N-1")
    parser.add_argument("--robots", choices=ROBOT_NAMES, nargs="+", default=list(ROBOT_NAMES))
    return parser


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Check every seed on every robot, print a summary and write the JSON file."""
    args = _parser().parse_args(argv)
    robots = {}
    for robot in args.robots:
        library = OptionLibrary.load(default_library_path(robot))
        records = [seed_record(library, robot, seed) for seed in range(args.seeds)]
        designed_out = [r["seed"] for r in records if not r["designed_reachable"]]
        unreachable = [r["seed"] for r in records if r["taken"] is None]
        alternative = [r["seed"] for r in records if r["taken"] not in (None, 0)]
        robots[robot] = {
            "seeds": args.seeds,
            "designed_out_of_reach": designed_out,
            "alternative_taken": alternative,
            "no_reachable_grasp": unreachable,
            "records": records,
        }
        print(
            f"{robot}: designed grasp out of joint 7's reach on {len(designed_out)}/"
            f"{args.seeds} seeds {designed_out}; an alternative grasp taken on "
            f"{alternative}; no reachable grasp on {len(unreachable)} {unreachable}"
        )
        for record in records:
            if record["taken"] is None:
                print(f"  seed {record['seed']}: {record['reason']}")
    report = {
        "benchmark": "grasp_reach",
        "machine": {"python": platform.python_version(), "processor": platform.machine()},
        "robots": robots,
    }
    write_output(args.json, json.dumps(report, indent=2) + "\n")
    return report


if __name__ == "__main__":
    sys.exit(run_main(main))
