"""Simulation throughput of the work cell and of the low-level env.

For both robots, in one run so the figures compare side by side:

- the Cartesian impedance controller's cost per call (µs), the compiled kernel
  (``implementation="compiled"``, the default) and the numpy reference implementation,
  interleaved, next to one ``mj_step`` of the full work cell (goal: the compiled controller at
  most 0.6 of it);
- raw ``mujoco.mj_step`` steps per second of the full scene (robot, gripper, feeder, assembly
  site, three blocks), the arm holding its home configuration under constant torques;
- physics steps per second inside ``IiwaBlockAssembly-v0``'s ``step`` (the impedance controller
  at every 1 ms step, random actions) and raw ``mj_step`` on that env's own ``MjModel`` from
  the states its steps started in (:func:`replayed_step_rate`), with their ratio (goal: at
  least 0.5), with either controller
  implementation (``controller_implementation``), alternating, for each of
  :data:`ENV_CASES` (1 and 3 blocks, fixed and variable impedance), with the compiled
  implementation's speed-up in env steps per second (goal: 2.5);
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

from hybrid_env.control import CartesianImpedanceController
from hybrid_env.control.impedance import IMPLEMENTATIONS
from hybrid_env.robot import ROBOT_NAMES
from hybrid_env.scene import HOME_Q, build_scene
from skills.cli import make_parser, run_main, write_output
from skills.file_arguments import output_file

RGBD_ROBOT = "iiwa14"
"""The robot whose env is also measured with the ``rgbd`` observation."""

ENV_CASES: dict[str, dict[str, object]] = {
    "1_block_fixed": {"n_blocks": 1, "impedance_mode": "fixed"},
    "3_blocks_fixed": {"n_blocks": 3, "impedance_mode": "fixed"},
    "1_block_variable": {"n_blocks": 1, "impedance_mode": "variable"},
    "3_blocks_variable": {"n_blocks": 3, "impedance_mode": "variable"},
}
"""The env arguments whose env rates are measured (the first is the env's default)."""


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


def controller_cost(robot: str, calls: int, repeats: int) -> dict[str, float]:
    """Microseconds per ``CartesianImpedanceController.compute`` of each implementation and
    per ``mj_step`` of ``robot``'s full work cell (three blocks), interleaved, medians over
    ``repeats`` of ``calls`` calls each. The controller sees joint states scattered ±0.05 rad
    and ±0.2 rad/s about the home configuration, and a new reference pose every 50 calls (the
    reference filter and slerp at work)."""
    scene = build_scene(robot=robot, n_blocks=3)
    rng = np.random.default_rng(0)
    states = [
        (HOME_Q + rng.uniform(-0.05, 0.05, 7), rng.uniform(-0.2, 0.2, 7)) for _ in range(calls)
    ]
    controllers = {
        name: CartesianImpedanceController(
            scene.robot.model, scene.robot.tcp_frame, implementation=name
        )
        for name in IMPLEMENTATIONS
    }
    data = mujoco.MjData(scene.model)
    scene.reset(data)
    mujoco.mj_forward(scene.model, data)
    data.ctrl[scene.arm_actuators] = data.qfrc_bias[scene.arm_dof]
    costs: dict[str, list[float]] = {name: [] for name in (*IMPLEMENTATIONS, "mj_step")}
    for _ in range(repeats):
        for name, controller in controllers.items():
            controller.reset(HOME_Q)
            position, quat = controller.current("position"), controller.current("quaternion")
            start = time.perf_counter()
            for k, (q, qd) in enumerate(states):
                if k % 50 == 0:
                    controller.set_reference(position + 0.001 * (k % 7), quat)
                controller.compute(q, qd)
            costs[name].append((time.perf_counter() - start) / calls * 1e6)
        start = time.perf_counter()
        for _ in range(calls):
            mujoco.mj_step(scene.model, data)
        costs["mj_step"].append((time.perf_counter() - start) / calls * 1e6)
    median = {name: float(np.median(values)) for name, values in costs.items()}
    return {
        "numpy_us": median["numpy"],
        "compiled_us": median["compiled"],
        "mj_step_full_cell_us": median["mj_step"],
        "compiled_over_mj_step": median["compiled"] / median["mj_step"],
        "numpy_over_mj_step": median["numpy"] / median["mj_step"],
        "speedup": median["numpy"] / median["compiled"],
    }


REPLAYED_STATE = mujoco.mjtState.mjSTATE_INTEGRATION
"""The part of ``MjData`` that :func:`replayed_step_rate` restores before each env step's raw
steps: everything ``mj_step`` reads (positions, velocities, controls, applied forces, mocap,
warm start, time)."""


def replayed_step_rate(model: mujoco.MjModel, states: np.ndarray, n_substeps: int) -> float:
    """Raw ``mujoco.mj_step`` calls per second from the states an env's steps started in:
    from each row of ``states`` (:data:`REPLAYED_STATE`, as ``mj_getState`` writes it),
    ``n_substeps`` steps under the controls of that moment, timed apart from the restoring.
    The same states as the env's own physics steps, so the contacts and constraints the two
    solve are alike (continuing from the last state instead measured the arm left under frozen
    torques: 22.6 to 28 µs a step depending on how long the env had run)."""
    data = mujoco.MjData(model)
    elapsed = 0.0
    for state in states:
        mujoco.mj_setState(model, data, state, REPLAYED_STATE)
        start = time.perf_counter()
        for _ in range(n_substeps):
            mujoco.mj_step(model, data)
        elapsed += time.perf_counter() - start
    return len(states) * n_substeps / elapsed


def env_rates(
    robot: str, env_steps: int, repeats: int, case: dict[str, object] | None = None
) -> dict[str, dict[str, float]]:
    """Per controller implementation: env steps per second, physics steps per second inside
    ``step``, and raw ``mj_step`` on that env's own model from the same states
    (:func:`replayed_step_rate`) in the same process, for the env
    arguments ``case`` (default: the env's defaults); the envs and implementations alternate,
    medians over ``repeats``. The row ``compiled_over_numpy`` holds the compiled
    implementation's speed-up in env steps per second and both physics ratios."""
    import gymnasium as gym

    import hybrid_env  # noqa: F401  (registers the env ids)

    envs = {
        name: gym.make(
            "hybrid_env/IiwaBlockAssembly-v0",
            robot=robot,
            controller_implementation=name,
            **(case or {}),
        ).unwrapped
        for name in IMPLEMENTATIONS
    }
    first = envs[IMPLEMENTATIONS[0]]
    first.reset(seed=0)
    first.action_space.seed(0)
    actions = [first.action_space.sample() * 0.3 for _ in range(env_steps)]
    env_rate: dict[str, list[float]] = {name: [] for name in envs}
    raw_rate: dict[str, list[float]] = {name: [] for name in envs}
    for _ in range(repeats):
        for name, env in envs.items():
            env.reset(seed=0)
            states = np.empty((env_steps, mujoco.mj_stateSize(env.model, REPLAYED_STATE)))
            elapsed = 0.0
            for action, state in zip(actions, states, strict=True):
                mujoco.mj_getState(env.model, env.data, state, REPLAYED_STATE)
                start = time.perf_counter()
                env.step(action)
                elapsed += time.perf_counter() - start
            env_rate[name].append(env_steps / elapsed)
            raw_rate[name].append(replayed_step_rate(env.model, states, env.n_substeps))
    rows = {}
    for name, env in envs.items():
        env.close()
        env_median = float(np.median(env_rate[name]))
        physics = env_median * env.n_substeps
        raw = float(np.median(raw_rate[name]))
        rows[name] = {
            "env_steps_per_second": env_median,
            "physics_steps_per_second_in_env": physics,
            "raw_mj_step_per_second_same_states": raw,
            "ratio_env_physics_to_raw": physics / raw,
            "control_freq_hz": env.control_freq,
        }
    compiled, numpy_row = rows["compiled"], rows["numpy"]
    rows["compiled_over_numpy"] = {
        "env_steps_speedup": compiled["env_steps_per_second"] / numpy_row["env_steps_per_second"],
        "ratio_env_physics_to_raw_numpy": numpy_row["ratio_env_physics_to_raw"],
        "ratio_env_physics_to_raw_compiled": compiled["ratio_env_physics_to_raw"],
    }
    return rows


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
    calls = 1000 if args.quick else 5000
    controllers = {name: controller_cost(name, calls, repeats) for name in ROBOT_NAMES}
    env_steps = 40 if args.quick else 200
    envs = {
        name: {case: env_rates(name, env_steps, repeats, args) for case, args in ENV_CASES.items()}
        for name in ROBOT_NAMES
    }
    rgbd = observation_mode_rates(RGBD_ROBOT, env_steps, repeats)
    report = {
        "benchmark": "env_throughput",
        "machine": {"python": platform.python_version(), "processor": platform.machine()},
        "mujoco": mujoco.__version__,
        "steps": steps,
        "repeats": repeats,
        "raw_mj_step": results,
        "controller": controllers,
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
    header = ("robot", "numpy µs", "compiled µs", "mj_step µs", "compiled/mj_step", "speed-up")
    print(
        f"{header[0]:8s} {header[1]:>9s} {header[2]:>12s} {header[3]:>11s} {header[4]:>17s} "
        f"{header[5]:>9s}"
    )
    for name, row in controllers.items():
        print(
            f"{name:8s} {row['numpy_us']:9.1f} {row['compiled_us']:12.1f} "
            f"{row['mj_step_full_cell_us']:11.1f} {row['compiled_over_mj_step']:17.2f} "
            f"{row['speedup']:9.2f}"
        )
    print()
    header = ("robot", "env", "controller", "env steps/s", "physics/s in env", "raw mj_step/s")
    print(
        f"{header[0]:8s} {header[1]:17s} {header[2]:>10s} {header[3]:>12s} {header[4]:>17s} "
        f"{header[5]:>14s} {'ratio':>6s} {'speed-up':>9s}"
    )
    for name, cases in envs.items():
        for case, rows in cases.items():
            for implementation in IMPLEMENTATIONS:
                row = rows[implementation]
                speedup = rows["compiled_over_numpy"]["env_steps_speedup"]
                print(
                    f"{name:8s} {case:17s} {implementation:>10s} "
                    f"{row['env_steps_per_second']:12.1f} "
                    f"{row['physics_steps_per_second_in_env']:17.0f} "
                    f"{row['raw_mj_step_per_second_same_states']:14.0f} "
                    f"{row['ratio_env_physics_to_raw']:6.3f} "
                    f"{speedup if implementation == 'compiled' else 1.0:9.2f}"
                )
    print(
        f"\n{RGBD_ROBOT} env steps/s: state {rgbd['state_steps_per_second']:.1f}, rgbd "
        f"{rgbd['rgbd_steps_per_second']:.1f} (ratio {rgbd['ratio']:.2f})"
    )
    write_output(args.json, json.dumps(report, indent=2) + "\n")
    return report


if __name__ == "__main__":
    sys.exit(run_main(main))
