"""What running the strategy benchmark on Ray costs, against the local process pool, in one run.

Starts a two-node Ray cluster on this machine's loopback interface (``ray.cluster_utils``, one
CPU per node, ``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``: both nodes bind 127.0.0.1), then runs
the same small grid of ``benchmarks.compare_strategies`` (iiwa 14, exact perception, no offset,
seeds 0..N-1) with 1 and 2 workers on the process pool and on the cluster, and reports per run:

- the scheduling overhead per episode: the backend's own time (hand-over to a worker, the
  worker's start, the result's return) over the episode's compute time, median and largest
  (goal: under 5 %), and the wait before the start (the queue included);
- the wall-clock time and the speed-up from 1 to 2 workers;
- whether every run gave the same episode records (the fields that do not depend on the
  machine, :data:`hybrid_env.evaluation.DETERMINISTIC_FIELDS`) and on which nodes they ran.

Both backends run each episode in a fresh worker process (OMPL's generator is seeded once per
process): the pool starts a fresh Python per episode, whose start and imports are part of its
overhead; Ray forks it from a long-lived actor per worker that imported everything once, whose
own start (once per worker, a Ray worker process and the imports) is part of the first
episodes' wait, not of their overhead.

Usage: ``python -m benchmarks.ray_overhead [--quick] --json OUT.json [--strategies
planning_only,hybrid] [--episodes 2]`` (``--quick``: planning_only, 2 episodes).
"""

from __future__ import annotations

import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from benchmarks.compare_strategies.grid import run_grid
from hybrid_env.evaluation import DETERMINISTIC_FIELDS, episode_key
from hybrid_env.execution import BackendSpec
from hybrid_env.strategies import STRATEGIES
from skills.arguments import integer, name_list
from skills.cli import CommandFailedError, make_parser, run_main, write_output
from skills.file_arguments import output_file

LOOPBACK_VARIABLE = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
"""Set to ``0`` before ray is imported: a local cluster then binds 127.0.0.1 only."""
WORKER_COUNTS: tuple[int, ...] = (1, 2)
"""The worker counts of the scaling comparison."""
NODE_CPUS = 1
"""CPUs of each of the two cluster nodes."""
LOOPBACK = "127.0.0.1:"
"""How the address of a cluster on the loopback interface begins."""


def _deterministic(document: dict[str, Any]) -> list[list[Any]]:
    """The machine-independent fields of every episode, in key order."""
    return [
        [list(episode_key(record)), *(record[name] for name in DETERMINISTIC_FIELDS)]
        for record in document["episodes"]
    ]


def measure(strategies: list[str], episodes: int, folder: Path) -> dict[str, Any]:
    """Run the grid on the pool and on a two-node loopback cluster with 1 and 2 workers.

    Args:
        strategies: the strategies of the grid.
        episodes: seeds 0..episodes-1.
        folder: where the runs' outputs go.

    Returns:
        ``runs`` (per backend and worker count: wall time, scheduling summary, nodes),
        ``speedup`` (1 → 2 workers per backend), ``identical_records`` and ``cluster_start_s``.
    """
    os.environ[LOOPBACK_VARIABLE] = "0"  # read when ray is first imported
    from ray._private import ray_constants
    from ray.cluster_utils import Cluster

    if ray_constants.ENABLE_RAY_CLUSTER:
        raise CommandFailedError(
            f"ray was imported before {LOOPBACK_VARIABLE}=0 was set; run with "
            f"{LOOPBACK_VARIABLE}=0 in the environment"
        )
    grid: dict[str, Any] = {
        "strategies": strategies,
        "robots": ("iiwa14",),
        "perceptions": ("exact",),
        "conditions": ("none",),
        "seeds": tuple(range(episodes)),
        "progress": False,
        "figures": False,
    }
    start = time.perf_counter()
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": NODE_CPUS})
    try:
        if not cluster.address.startswith(LOOPBACK):
            raise CommandFailedError(f"the cluster bound {cluster.address}, not {LOOPBACK}")
        cluster.add_node(num_cpus=NODE_CPUS)
        cluster.wait_for_nodes()
        cluster_start = time.perf_counter() - start
        backends = {"pool": BackendSpec(), "ray": BackendSpec("ray", cluster.address)}
        runs: dict[str, dict[str, Any]] = {}
        records = []
        for name, spec in backends.items():
            for workers in WORKER_COUNTS:
                label = f"{name}_{workers}"
                document = run_grid(folder / f"{label}.json", workers=workers, backend=spec, **grid)
                records.append(_deterministic(document))
                runs[label] = {
                    "backend": document["backend"],
                    "workers": workers,
                    "episodes": document["executed"],
                    "wall_time_s": document["wall_time_s"],
                    "scheduling": document["scheduling"],
                }
    finally:
        cluster.shutdown()
    speedup = {
        name: runs[f"{name}_1"]["wall_time_s"] / runs[f"{name}_2"]["wall_time_s"]
        for name in backends
    }
    return {
        "cluster_start_s": cluster_start,
        "runs": runs,
        "speedup_1_to_2_workers": speedup,
        "identical_records": all(other == records[0] for other in records[1:]),
        "grid": {"strategies": strategies, "episodes": episodes},
    }


def _line(label: str, run: dict[str, Any]) -> str:
    """One run as a table row."""
    timing = run["scheduling"]
    return (
        f"| {label} | {run['episodes']} | {run['wall_time_s']:.1f} | "
        f"{timing['overhead_s_median']:.2f} | {100 * timing['overhead_ratio_median']:.2f} | "
        f"{100 * timing['overhead_ratio_max']:.2f} | {timing['compute_s_median']:.1f} | "
        f"{timing['wait_s_median']:.1f} | {len(timing['nodes'])} |"
    )


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Parse the command line, measure, print the table; return the JSON document."""
    parser = make_parser("benchmarks.ray_overhead", __doc__)
    parser.add_argument(
        "--json", type=output_file(".json"), required=True, help="the JSON output file"
    )
    parser.add_argument("--quick", action="store_true", help="planning_only, 2 episodes")
    parser.add_argument(
        "--strategies",
        type=name_list(STRATEGIES, "strategy"),
        help="comma-separated (default planning_only,hybrid)",
    )
    parser.add_argument("--episodes", type=integer(1), help="seeds per strategy (default 2)")
    args = parser.parse_args(argv)
    default = ["planning_only"] if args.quick else ["planning_only", "hybrid"]
    with tempfile.TemporaryDirectory() as folder:
        result = measure(args.strategies or default, args.episodes or 2, Path(folder))
    result["machine"] = {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "load_average_1min": os.getloadavg()[0],
    }
    result["command"] = [sys.executable, "-m", "benchmarks.ray_overhead", *(argv or sys.argv[1:])]
    write_output(args.json, json.dumps(result, indent=2) + "\n")
    print(
        "| run | episodes | wall (s) | overhead median (s) | overhead / compute median (%) | "
        "max (%) | compute median (s) | wait median (s) | nodes |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for label, run in result["runs"].items():
        print(_line(label, run))
    speedup = result["speedup_1_to_2_workers"]
    print(
        f"speed-up 1 → 2 workers: pool {speedup['pool']:.2f}×, ray {speedup['ray']:.2f}×; "
        f"identical records: {result['identical_records']}; cluster start "
        f"{result['cluster_start_s']:.1f} s; load average "
        f"{result['machine']['load_average_1min']:.1f}"
    )
    return result


if __name__ == "__main__":
    sys.exit(run_main(main))
