"""Simulation throughput of the work cell and of the low-level env.

For both robots, in one run so the figures compare side by side:

- raw ``mujoco.mj_step`` steps per second of the full scene (robot, gripper, feeder, assembly
  site, three blocks), the arm holding its home configuration under constant torques;
- physics steps per second inside ``IiwaBlockAssembly-v0``'s ``step`` (the impedance controller
  at every 1 ms step, random actions) and raw ``mj_step`` on that env's own ``MjModel`` and
  ``MjData`` right after, with their ratio (goal: at least 0.5);
- env steps per second at 20 Hz (robosuite publishes 20-100 env steps per second for its
  MuJoCo envs at 20 Hz control);
- for the iiwa 14, env steps per second with ``observation_mode="rgbd"`` (an 84 × 84 colour
  and noisy depth image every step, :mod:`hybrid_env.envs.images`) and with the state
  observation, alternating, and their ratio.

Usage: ``python -m benchmarks.env_throughput [--quick] --json OUT.json``
"""

from __future__ import annotations

import json
import platform
import sys
import time

import mujoco
import numpy as np

from hybrid_env.robot import ROBOT_NAMES
from hybrid_env.scene import build_scene
from skills.cli import make_parser, run_main, write_output
from skills.file_arguments import output_file

RGBD_ROBOT = "iiwa14"
"""The robot whose env is also measured with the ``rgbd`` observation."""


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


def env_rates(robot: str, env_steps: int, repeats: int) -> dict[str, float]:
    """Env steps per second, physics steps per second inside ``step``, and raw ``mj_step`` on
    the env's own model in the same process, alternating, medians over ``repeats``."""
    import gymnasium as gym

    import hybrid_env  # noqa: F401  (registers the env ids)

    env = gym.make("hybrid_env/IiwaBlockAssembly-v0", robot=robot).unwrapped
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() * 0.3 for _ in range(env_steps)]
    env_rate, raw_rate = [], []
    for _ in range(repeats):
        env.reset(seed=0)
        start = time.perf_counter()
        for action in actions:
            env.step(action)
        env_rate.append(env_steps / (time.perf_counter() - start))
        steps = env_steps * env.n_substeps
        start = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(env.model, env.data)
        raw_rate.append(steps / (time.perf_counter() - start))
    env.close()
    env_median = float(np.median(env_rate))
    physics = env_median * env.n_substeps
    raw = float(np.median(raw_rate))
    return {
        "env_steps_per_second": env_median,
        "physics_steps_per_second_in_env": physics,
        "raw_mj_step_per_second_same_model": raw,
        "ratio_env_physics_to_raw": physics / raw,
        "control_freq_hz": env.control_freq,
    }


def observation_mode_rates(robot: str, env_steps: int, repeats: int) -> dict[str, float]:
    """Env steps per second of ``robot``'s env with the ``state`` and the ``rgbd`` observation,
    alternating (the same seed and actions), medians over ``repeats``, and their ratio."""
    import gymnasium as gym

    import hybrid_env  # noqa: F401  (registers the env ids)

    modes = ("state", "rgbd")
    envs = {
        mode: gym.make("hybrid_env/IiwaBlockAssembly-v0", robot=robot, observation_mode=mode)
        for mode in modes
    }
    envs["state"].action_space.seed(0)
    actions = [envs["state"].action_space.sample() * 0.3 for _ in range(env_steps)]
    rates: dict[str, list[float]] = {mode: [] for mode in modes}
    for _ in range(repeats):
        for mode, env in envs.items():
            env.reset(seed=0)
            start = time.perf_counter()
            for action in actions:
                env.step(action)
            rates[mode].append(env_steps / (time.perf_counter() - start))
    for env in envs.values():
        env.close()
    state, rgbd = (float(np.median(rates[mode])) for mode in modes)
    return {"state_steps_per_second": state, "rgbd_steps_per_second": rgbd, "ratio": rgbd / state}


def main(argv: list[str] | None = None) -> dict[str, object]:
    """Run the benchmark, print a table and write the JSON file."""
    parser = make_parser("benchmarks.env_throughput", __doc__)
    parser.add_argument("--quick", action="store_true", help="fewer steps and repeats")
    parser.add_argument("--json", type=output_file(".json"), required=True, help="output JSON file")
    args = parser.parse_args(argv)
    steps, repeats = (2000, 3) if args.quick else (10000, 5)
    results = {name: raw_step_rate(name, steps, repeats) for name in ROBOT_NAMES}
    env_steps = 40 if args.quick else 200
    envs = {name: env_rates(name, env_steps, repeats) for name in ROBOT_NAMES}
    rgbd = observation_mode_rates(RGBD_ROBOT, env_steps, repeats)
    report = {
        "benchmark": "env_throughput",
        "machine": {"python": platform.python_version(), "processor": platform.machine()},
        "mujoco": mujoco.__version__,
        "steps": steps,
        "repeats": repeats,
        "raw_mj_step": results,
        "env": envs,
        "observation_modes": {RGBD_ROBOT: rgbd},
    }
    print(f"{'robot':8s} {'mj_step/s (median)':>20s} {'min':>10s} {'max':>10s} {'x realtime':>11s}")
    for name, row in results.items():
        print(
            f"{name:8s} {row['steps_per_second_median']:20.0f} {row['steps_per_second_min']:10.0f} "
            f"{row['steps_per_second_max']:10.0f} {row['realtime_factor']:11.1f}"
        )
    print()
    header = ("robot", "env steps/s", "physics/s in env", "raw mj_step/s", "ratio")
    print(f"{header[0]:8s} {header[1]:>12s} {header[2]:>17s} {header[3]:>14s} {header[4]:>6s}")
    for name, row in envs.items():
        print(
            f"{name:8s} {row['env_steps_per_second']:12.0f} "
            f"{row['physics_steps_per_second_in_env']:17.0f} "
            f"{row['raw_mj_step_per_second_same_model']:14.0f} "
            f"{row['ratio_env_physics_to_raw']:6.2f}"
        )
    print(
        f"\n{RGBD_ROBOT} env steps/s: state {rgbd['state_steps_per_second']:.1f}, rgbd "
        f"{rgbd['rgbd_steps_per_second']:.1f} (ratio {rgbd['ratio']:.2f})"
    )
    write_output(args.json, json.dumps(report, indent=2) + "\n")
    return report


if __name__ == "__main__":
    sys.exit(run_main(main))
