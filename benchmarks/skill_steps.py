"""What a skill's 1 ms step costs, call by call, and what whole skill episodes cost.

A skill (a reach along its planned path, a DMP, a straight move) drives the controller's
reference at every 1 ms physics step and steps the physics itself. For both robots, in one run:

- microseconds per call, interleaved, medians over the repeats: one ``mujoco.mj_step`` of the
  default low-level env's model (on a copy of its data), one ``env.physics_step()`` (the
  compiled loop for one step: sensors, control law, safety, ``mj_step``, bookkeeping), one
  ``env.set_reference`` to the measured TCP pose (the reference guard and the controller's
  reference), one :meth:`~skills.dmp.cartesian.CartesianDMP.step` of the robot's first fine
  skill with phase-stopping feedback, one physics step of ``env.follow_reference`` along a
  held reference in blocks of :data:`STREAM_BLOCK` (what a reach's path phase costs a step);
  and ``physics_step`` ÷ ``mj_step``;
- seeded episodes (the strategies of :mod:`hybrid_env.strategies` and, for the iiwa 14, the
  learned options policy ``configs/policies/ppo_options_full.zip`` over its training range):
  wall-clock and simulated seconds, and physics steps per wall-clock second.

Usage: ``python -m benchmarks.skill_steps [--quick] [--episodes N] --json OUT.json``
(``--episodes 0`` measures the calls only).
"""

from __future__ import annotations

import json
import platform
import sys
import time
from collections.abc import Callable

import gymnasium as gym
import mujoco
import numpy as np

import hybrid_env  # noqa: F401  (registers the env ids)
from hybrid_env.control.reference_stream import ReferenceStream
from hybrid_env.fine import tcp_pose
from hybrid_env.options.library import OptionLibrary, default_library_path
from hybrid_env.resources import config_path
from hybrid_env.robot import ROBOT_NAMES
from hybrid_env.strategies import run_episode
from hybrid_env.training.strategy import LoadedPolicy, run_learned_episode
from skills.arguments import integer
from skills.cli import make_parser, run_main, write_output
from skills.file_arguments import output_file

CALLS = ("mj_step", "physics_step", "set_reference", "dmp_step", "stream_step")
"""The per-call measurements, in the order they are interleaved (``stream_step``: one physics
step of ``env.follow_reference`` in blocks of :data:`STREAM_BLOCK`, the reach's path phase)."""

STREAM_BLOCK = 10
"""Steps per ``follow_reference`` call (the options robot's blocks, between its log samples)."""

OFFSET = 0.16
"""The strategies' feeder and site offset range (m), as the README's episode figures."""

LEARNED_RANGE = ((-0.16, 0.40), (-0.16, 0.16))
"""The learned policy's offset range (m): x, y of its training config."""


def call_costs(robot: str, calls: int, repeats: int) -> dict[str, float]:
    """Microseconds per call of each of :data:`CALLS` on ``robot``'s default low-level env,
    interleaved, medians over ``repeats`` rounds of ``calls`` calls each."""
    env = gym.make("hybrid_env/IiwaBlockAssembly-v0", robot=robot).unwrapped
    env.reset(seed=0)
    position, quaternion = tcp_pose(env)
    raw = mujoco.MjData(env.model)
    library = OptionLibrary.load(default_library_path(robot))
    dmp = next(iter(library.fine.values())).dmp
    run = [dmp.begin(position_error_gain=20.0, orientation_error_gain=2.0)]

    def dmp_step() -> None:
        state = run[0]
        run[0] = dmp.step(state, 0.001, state.position, state.quaternion)

    q = env.data.qpos[env.scene.arm_qpos]
    held = ReferenceStream(
        *(np.repeat(value[None], STREAM_BLOCK, axis=0) for value in (position, quaternion)),
        np.zeros((STREAM_BLOCK, 6)),
        np.repeat(q[None], STREAM_BLOCK, axis=0),
    )
    record = (np.empty((STREAM_BLOCK, len(q))), np.empty((STREAM_BLOCK, len(q))))

    def stream_block() -> None:
        if env.follow_reference(held, 0, record) != STREAM_BLOCK:
            raise RuntimeError(f"{robot}: the held reference did not stream")

    work: dict[str, Callable[[], None]] = {
        "mj_step": lambda: mujoco.mj_step(env.model, raw),
        "physics_step": env.physics_step,
        "set_reference": lambda: env.set_reference(position, quaternion),
        "dmp_step": dmp_step,
        "stream_step": stream_block,
    }
    steps = {name: STREAM_BLOCK if name == "stream_step" else 1 for name in CALLS}
    times: dict[str, list[float]] = {name: [] for name in CALLS}
    for _ in range(repeats):
        mujoco.mj_copyData(raw, env.model, env.data)
        run[0] = dmp.begin(position_error_gain=20.0, orientation_error_gain=2.0)
        for name in CALLS:
            call, count = work[name], max(1, calls // steps[name])
            start = time.perf_counter()
            for _ in range(count):
                call()
            times[name].append((time.perf_counter() - start) / (count * steps[name]) * 1e6)
    held = env.safety.reason is None and not env.sim_unstable
    env.close()
    if not held:
        raise RuntimeError(f"{robot}: the arm did not hold still while its steps were timed")
    costs = {f"{name}_us": float(np.median(times[name])) for name in CALLS}
    costs["physics_step_over_mj_step"] = costs["physics_step_us"] / costs["mj_step_us"]
    return costs


def episode_cost(
    kind: str, robot: str, seed: int, policy: LoadedPolicy | None = None
) -> dict[str, object]:
    """Wall-clock and simulated seconds of one seeded episode of ``kind``: a strategy of
    :mod:`hybrid_env.strategies` at ±:data:`OFFSET`, or ``"learned_options"`` with ``policy``
    over :data:`LEARNED_RANGE`."""
    start = time.perf_counter()
    if policy is None:
        result = run_episode(kind, robot=robot, seed=seed, pick_offset=OFFSET, place_offset=OFFSET)
        simulated = float(result.duration)
    else:
        learned = run_learned_episode(
            policy, robot=robot, seed=seed, pick_offset=LEARNED_RANGE, place_offset=LEARNED_RANGE
        )
        result, simulated = learned, float(learned.duration)
    wall = time.perf_counter() - start
    return {
        "kind": kind,
        "robot": robot,
        "seed": seed,
        "success": bool(result.success),
        "wall_s": wall,
        "simulated_s": simulated,
        "physics_steps_per_wall_s": simulated / 0.001 / wall,
    }


def main(argv: list[str] | None = None) -> dict[str, object]:
    """Run the benchmark, print the figures and write the JSON file."""
    parser = make_parser("benchmarks.skill_steps", __doc__)
    parser.add_argument("--quick", action="store_true", help="fewer calls, repeats and seeds")
    parser.add_argument(
        "--episodes",
        type=integer(0),
        default=None,
        help="seeded episodes per strategy and robot (default 2, 1 with --quick; 0: none)",
    )
    parser.add_argument("--json", type=output_file(".json"), required=True, help="output JSON file")
    args = parser.parse_args(argv)
    calls, repeats = (1000, 3) if args.quick else (4000, 5)
    n_episodes = (1 if args.quick else 2) if args.episodes is None else args.episodes
    costs = {robot: call_costs(robot, calls, repeats) for robot in ROBOT_NAMES}
    episodes: list[dict[str, object]] = []
    if n_episodes:
        policy = LoadedPolicy.load(config_path("policies", "ppo_options_full.zip"))
        episode_cost("hybrid", "iiwa14", 0)
        for seed in range(1, n_episodes + 1):
            for robot in ROBOT_NAMES:
                for kind in ("hybrid", "dmp_only"):
                    episodes.append(episode_cost(kind, robot, seed))
            episodes.append(episode_cost("learned_options", "iiwa14", seed, policy))
    report = {
        "benchmark": "skill_steps",
        "machine": {"python": platform.python_version(), "processor": platform.machine()},
        "mujoco": mujoco.__version__,
        "calls": calls,
        "repeats": repeats,
        "call_costs": costs,
        "episodes": episodes,
    }
    print(f"{'robot':8s} " + " ".join(f"{name + ' µs':>17s}" for name in CALLS) + "  ratio")
    for robot, row in costs.items():
        values = " ".join(f"{row[f'{name}_us']:17.1f}" for name in CALLS)
        print(f"{robot:8s} {values}  {row['physics_step_over_mj_step']:5.2f}")
    for row in episodes:
        print(
            f"{row['kind']:16s} {row['robot']:7s} seed {row['seed']}: {row['wall_s']:6.2f} s for "
            f"{row['simulated_s']:6.2f} simulated s ({row['physics_steps_per_wall_s']:6.0f} "
            f"physics steps/s), success {row['success']}"
        )
    write_output(args.json, json.dumps(report, indent=2) + "\n")
    return report


if __name__ == "__main__":
    sys.exit(run_main(main))
