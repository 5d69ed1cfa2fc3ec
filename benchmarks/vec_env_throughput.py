"""Env steps per second of a training config's envs: ``SubprocVecEnv`` against ``RayVecEnv``.

For each kind, in one run so that the figures compare side by side: the config's envs
(``n_envs`` of them, seeded), a few warm-up steps, then the same seeded random actions for
``--steps`` vectorised steps (auto-resets included), timed. The Ray envs run on a local Ray
instance bound to the loopback interface, or on the cluster at ``--address``.

Usage: ``python -m benchmarks.vec_env_throughput [--config CONFIG.yaml] [--n-envs N]
[--steps N] [--address ADDR] --json OUT.json``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import sys
import time
from pathlib import Path

import numpy as np

from hybrid_env.resources import config_path
from hybrid_env.training.config import ADDRESS_PATTERN, load_config
from hybrid_env.training.envs import make_vec_env
from skills.arguments import integer
from skills.cli import make_parser, run_main, write_output
from skills.file_arguments import existing_file, output_file

WARM_UP_STEPS = 5
"""Vectorised steps before the timing starts (the envs' first resets and plans)."""
KINDS: tuple[str, ...] = ("subproc", "ray")
"""The vectorised env kinds compared."""


def step_rate(
    path: Path, n_envs: int, kind: str, steps: int, address: str | None
) -> dict[str, float]:
    """Env steps per second (all envs together) of ``steps`` vectorised steps of ``n_envs``
    envs of the config at ``path`` as ``kind`` (at the Ray cluster ``address``, None: a local
    instance), and the seconds (s) the envs took to start."""
    overrides: dict[str, object] = {"n_envs": n_envs, "vec_env": kind}
    if kind == "ray" and address is not None:
        overrides["ray_address"] = address
    config = load_config(path, overrides)
    start = time.perf_counter()
    envs = make_vec_env(config, config.n_envs, config.seed)
    try:
        envs.reset()
        started = time.perf_counter() - start
        rng = np.random.default_rng(config.seed)
        space = envs.action_space
        shape = (config.n_envs, *space.shape)
        for _ in range(WARM_UP_STEPS):
            envs.step(rng.uniform(space.low, space.high, size=shape).astype(space.dtype))
        start = time.perf_counter()
        for _ in range(steps):
            envs.step(rng.uniform(space.low, space.high, size=shape).astype(space.dtype))
        elapsed = time.perf_counter() - start
    finally:
        envs.close()
    return {"env_steps_per_second": steps * config.n_envs / elapsed, "start_seconds": started}


def _ray_address(text: str) -> str:
    """``--address`` as the training config accepts ``ray_address`` (checked before any env
    is built, not after the subprocess envs have been timed)."""
    if re.fullmatch(ADDRESS_PATTERN, text) is None:
        raise argparse.ArgumentTypeError(
            f"expected auto, local, HOST:PORT or ray://HOST:PORT, got {text!r}"
        )
    return text


def main(argv: list[str] | None = None) -> dict[str, object]:
    """Run the benchmark, print a table and write the JSON file."""
    parser = make_parser("benchmarks.vec_env_throughput", __doc__)
    parser.add_argument(
        "--config",
        type=existing_file(".yaml", what="training config"),
        default=config_path("train", "sac_her_lowlevel.yaml"),
        help="a training config (default: the low-level SAC config)",
    )
    parser.add_argument("--n-envs", type=integer(1), default=2, help="envs of each kind")
    parser.add_argument("--steps", type=integer(1), default=200, help="vectorised steps timed")
    parser.add_argument(
        "--address", type=_ray_address, help="a Ray cluster (default: a local instance)"
    )
    parser.add_argument("--json", type=output_file(".json"), required=True, help="output JSON file")
    args = parser.parse_args(argv)
    if args.address is None:
        os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")  # loopback only
    path = Path(args.config)
    rates = {kind: step_rate(path, args.n_envs, kind, args.steps, args.address) for kind in KINDS}
    ratio = rates["ray"]["env_steps_per_second"] / rates["subproc"]["env_steps_per_second"]
    report = {
        "benchmark": "vec_env_throughput",
        "machine": {
            "python": platform.python_version(),
            "processor": platform.machine(),
            "cpus": os.cpu_count(),
            "load_average_1min": os.getloadavg()[0],
        },
        "config": str(args.config),
        "n_envs": args.n_envs,
        "steps": args.steps,
        "rates": rates,
        "ratio_ray_to_subproc": ratio,
    }
    print(f"{'vec_env':8s} {'env steps/s':>12s} {'start (s)':>10s}")
    for kind, row in rates.items():
        print(f"{kind:8s} {row['env_steps_per_second']:12.1f} {row['start_seconds']:10.1f}")
    print(f"ray / subproc: {ratio:.2f}")
    write_output(args.json, json.dumps(report, indent=2) + "\n")
    return report


if __name__ == "__main__":
    sys.exit(run_main(main))
