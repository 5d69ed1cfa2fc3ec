"""Simulation throughput of the work cell.

Measures raw ``mujoco.mj_step`` steps per second of the full scene (robot, gripper, feeder,
assembly site and the blocks) for both robots, with the arm holding its home configuration under
constant torques, in one run so the figures compare side by side.

Usage: ``python -m benchmarks.env_throughput [--quick] --json OUT.json``
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import mujoco
import numpy as np

from hybrid_env.robot import ROBOT_NAMES
from hybrid_env.scene import build_scene
from skills.fileio import atomic_write_text


def raw_step_rate(robot: str, steps: int, repeats: int) -> dict[str, float]:
    """Median and spread of ``mj_step`` calls per second for ``robot``'s full work cell."""
    scene = build_scene(robot=robot, n_blocks=3)
    data = mujoco.MjData(scene.model)
    rates = []
    for _ in range(repeats):
        scene.reset(data)
        mujoco.mj_forward(scene.model, data)
        data.ctrl[scene.arm_actuators] = data.qfrc_bias[scene.arm_dof]
        start = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(scene.model, data)
        rates.append(steps / (time.perf_counter() - start))
    return {
        "steps_per_second_median": float(np.median(rates)),
        "steps_per_second_min": float(np.min(rates)),
        "steps_per_second_max": float(np.max(rates)),
        "realtime_factor": float(np.median(rates) * scene.model.opt.timestep),
        "nq": int(scene.model.nq),
        "ngeom": int(scene.model.ngeom),
    }


def main(argv: list[str] | None = None) -> dict[str, object]:
    """Run the benchmark, print a table and write the JSON file."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer steps and repeats")
    parser.add_argument("--json", type=Path, required=True, help="output JSON file")
    args = parser.parse_args(argv)
    steps, repeats = (2000, 3) if args.quick else (10000, 5)
    results = {name: raw_step_rate(name, steps, repeats) for name in ROBOT_NAMES}
    report = {
        "benchmark": "env_throughput",
        "machine": {"python": platform.python_version(), "processor": platform.machine()},
        "mujoco": mujoco.__version__,
        "steps": steps,
        "repeats": repeats,
        "raw_mj_step": results,
    }
    print(f"{'robot':8s} {'mj_step/s (median)':>20s} {'min':>10s} {'max':>10s} {'x realtime':>11s}")
    for name, row in results.items():
        print(
            f"{name:8s} {row['steps_per_second_median']:20.0f} {row['steps_per_second_min']:10.0f} "
            f"{row['steps_per_second_max']:10.0f} {row['realtime_factor']:11.1f}"
        )
    atomic_write_text(args.json, json.dumps(report, indent=2) + "\n")
    return report


if __name__ == "__main__":
    main()
