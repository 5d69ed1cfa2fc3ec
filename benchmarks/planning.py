"""Reach planning in the work cell: planning time, success and safety per OMPL planner.

For each planner (RRTConnect, BIT*, PRM*) it plans, on the iiwa 14's work cell with the
:class:`hybrid_env.collision.WorkCellChecker` and a planning margin of 0.015 m, from seeded random
collision-free start configurations (TCP over the table, at least 5 cm above it, the start
keeping the planning margin) to the stored ``grasp`` and ``assembly`` configurations
(``configs/configurations/iiwa14.yaml``). Reported per planner: the median and 90th percentile
(ms) of the search, the simplification, the time parameterisation (interpolation and toppra),
the planner's own dense check and the whole query, over the successful queries; the success
rate; and how many returned trajectories collide in an independent dense re-check (0.005 rad,
margin 0) of the geometric path and of the timed trajectory (should be 0). It also measures
the checker's time per validity check (µs) on the start configurations' distribution, and how
many queries a straight joint-space segment would solve (how open the cell is).

The goal is a median total below 50 ms for RRTConnect; the JSON says whether it holds.

Usage: ``python -m benchmarks.planning [--quick] --json OUT.json``
"""

from __future__ import annotations

import json
import platform
import sys
import time

import mujoco
import numpy as np

from hybrid_env.collision import WorkCellChecker, sample_free_configurations
from hybrid_env.resources import config_path
from hybrid_env.robot import ARM_JOINTS
from hybrid_env.scene import build_scene
from skills.cli import make_parser, run_main, write_output
from skills.configurations import ConfigurationStore
from skills.file_arguments import output_file
from skills.planning import (
    PLANNER_NAMES,
    JointSpacePlanner,
    PlannerSettings,
    PlanResult,
    seed_ompl,
)

ROBOT = "iiwa14"
CONFIG_FILE = config_path("configurations", f"{ROBOT}.yaml")
GOALS: tuple[str, ...] = ("grasp", "assembly")
PLANNING_MARGIN = 0.015
DENSE_STEP = 0.005
TIME_LIMIT = 2.0
SEED = 7
GOAL_TOTAL_MS = 50.0
STAGES: tuple[str, ...] = (
    "planning",
    "simplification",
    "time_parameterisation",
    "dense_check",
    "total",
)


def _statistics(values: list[float]) -> dict[str, float | None]:
    """Median and 90th percentile (ms) of durations in seconds; ``None`` without values."""
    if not values:
        return {"median_ms": None, "p90_ms": None}
    ms = 1000.0 * np.asarray(values)
    return {"median_ms": float(np.median(ms)), "p90_ms": float(np.percentile(ms, 90))}


def recheck(checker: WorkCellChecker, result: PlanResult) -> bool:
    """Whether a successful result's path and trajectory pass a dense re-check at margin 0."""
    path = checker.check_path(result.path, max_step=DENSE_STEP)
    timed = checker.check_path(result.trajectory.dense_positions(DENSE_STEP), max_step=DENSE_STEP)
    return path.collision_free and timed.collision_free


def straight_segments_free(
    checker: WorkCellChecker, starts: np.ndarray, goals: dict[str, np.ndarray]
) -> int:
    """How many start-goal queries a straight joint-space segment solves at the planning margin
    (checked every 0.05 rad, like the planners' edges): how open the cell is."""
    return sum(
        checker.check_path(
            np.array([start, goal]), max_step=0.05, margin=PLANNING_MARGIN
        ).collision_free
        for start in starts
        for goal in goals.values()
    )


def check_time_us(checker: WorkCellChecker, configurations: np.ndarray, margin: float) -> float:
    """Mean wall-clock time (µs) of one validity check over ``configurations``."""
    began = time.perf_counter()
    for q in configurations:
        checker(q, margin=margin)
    return 1e6 * (time.perf_counter() - began) / len(configurations)


def run_planner(
    planner: JointSpacePlanner,
    checker: WorkCellChecker,
    name: str,
    starts: np.ndarray,
    goals: dict[str, np.ndarray],
) -> dict[str, object]:
    """Plan every start to every goal with planner ``name``; its figures."""
    settings = PlannerSettings(
        planner=name,
        planning_margin=PLANNING_MARGIN,
        time_limit=TIME_LIMIT,
        dense_check_step=DENSE_STEP,
    )
    durations: dict[str, list[float]] = {stage: [] for stage in STAGES}
    failures: list[str] = []
    collisions = 0
    queries = 0
    for start in starts:
        for goal_name, goal in goals.items():
            queries += 1
            result = planner.plan(start, goal, settings)
            if not result.success:
                failures.append(f"{goal_name}: {result.reason}")
                continue
            for stage in STAGES:
                durations[stage].append(getattr(result.timings, stage))
            collisions += not recheck(checker, result)
    return {
        "queries": queries,
        "success_rate": (queries - len(failures)) / queries,
        "dense_check_collisions": collisions,
        "failures": failures,
        **{stage: _statistics(durations[stage]) for stage in STAGES},
    }


def _print_table(report: dict[str, object]) -> None:
    print(
        f"work cell {report['robot']}, margin {report['planning_margin']} m, "
        f"{report['starts']} starts x {len(GOALS)} goals; times in ms (median / p90)"
    )
    header = f"{'planner':11s} {'success':>8s} {'collide':>8s}"
    for stage in STAGES:
        header += f" {stage[:14]:>15s}"
    print(header)
    for name, row in report["planners"].items():
        line = f"{name:11s} {row['success_rate']:8.0%} {row['dense_check_collisions']:8d}"
        for stage in STAGES:
            median, p90 = row[stage]["median_ms"], row[stage]["p90_ms"]
            cell = "-" if median is None else f"{median:.1f} / {p90:.1f}"
            line += f" {cell:>15s}"
        print(line)
    checks = report["validity_check_us"]
    print(
        f"validity check: {checks['margin_0']:.1f} us at margin 0, "
        f"{checks['planning_margin']:.1f} us at {report['planning_margin']} m"
    )
    queries = report["starts"] * len(GOALS)
    print(f"straight joint-space segment free: {report['straight_segment_free']} of {queries}")
    verdict = "holds" if report["goal"]["met"] else "does NOT hold"
    print(f"goal RRTConnect median total < {GOAL_TOTAL_MS:.0f} ms: {verdict}")


def main(argv: list[str] | None = None) -> dict[str, object]:
    """Run the benchmark, print a table and write the JSON file; returns the report."""
    parser = make_parser("benchmarks.planning", __doc__)
    parser.add_argument("--quick", action="store_true", help="few starts, for a smoke test")
    parser.add_argument("--json", type=output_file(".json"), required=True, help="output JSON file")
    args = parser.parse_args(argv)
    seed_ompl(SEED)
    n_starts, n_timing = (3, 2000) if args.quick else (30, 20000)
    scene = build_scene(robot=ROBOT, n_blocks=1, block_seed=0)
    checker = WorkCellChecker(scene)
    limits = scene.robot.limits
    store = ConfigurationStore(CONFIG_FILE, ROBOT, ARM_JOINTS, limits.lower, limits.upper)
    goals = {name: store.get(name) for name in GOALS}
    rng = np.random.default_rng(SEED)
    starts = sample_free_configurations(checker, n_starts, rng, margin=PLANNING_MARGIN)
    timing_set = sample_free_configurations(checker, n_timing, rng)
    check_us = {
        "margin_0": check_time_us(checker, timing_set, 0.0),
        "planning_margin": check_time_us(checker, timing_set, PLANNING_MARGIN),
    }
    with JointSpacePlanner(limits.lower, limits.upper, limits.velocity, checker) as planner:
        planners = {
            name: run_planner(planner, checker, name, starts, goals) for name in PLANNER_NAMES
        }
    rrt_median = planners["RRTConnect"]["total"]["median_ms"]
    report: dict[str, object] = {
        "benchmark": "planning",
        "machine": {"python": platform.python_version(), "processor": platform.machine()},
        "mujoco": mujoco.__version__,
        "robot": ROBOT,
        "planning_margin": PLANNING_MARGIN,
        "dense_step": DENSE_STEP,
        "time_limit": TIME_LIMIT,
        "seed": SEED,
        "starts": n_starts,
        "goals": {name: goal.tolist() for name, goal in goals.items()},
        "validity_check_us": check_us,
        "straight_segment_free": straight_segments_free(checker, starts, goals),
        "planners": planners,
        "goal": {
            "rrtconnect_total_median_ms": rrt_median,
            "limit_ms": GOAL_TOTAL_MS,
            "met": rrt_median is not None and rrt_median < GOAL_TOTAL_MS,
        },
    }
    _print_table(report)
    write_output(args.json, json.dumps(report, indent=2) + "\n")
    return report


if __name__ == "__main__":
    sys.exit(run_main(main))
