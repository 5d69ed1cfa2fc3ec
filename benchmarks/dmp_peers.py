"""Cartesian DMPs: skills.dmp side by side with movement_primitives' CartesianDMP.

One seeded demonstration (1000 samples over 2 s: a smooth 3-D path with bumps and an
orientation change of about 45°), 15 basis functions per dimension for both libraries, one run:

- fit time, single-rollout time and reproduction error (position mm, orientation degrees, mean
  and max over the demonstration's samples);
- batched throughput: rollouts per second of ``skills.dmp.batch.batch_rollout`` at B = 1000
  against the peer's rollouts per second in a Python loop;
- reproduction error against the number of basis functions (3 to 30), also drawn as a PNG
  next to the JSON file.

Ours fits the samples unfiltered (``cutoff_hz=None``), as the peer does, so both regress on the
same data. Both integrate at the demonstration's sampling step (the peer with ``int_dt = dt``,
its default step functions ``rk4-cython`` and ``cython``). Times are medians of
``time.perf_counter`` over rounds that time ours and the peer's in alternation after a warm-up
call; torch runs on one CPU thread (the peer is single-threaded too).

Usage: ``python -m benchmarks.dmp_peers [--quick] --json OUT.json``
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from matplotlib.figure import Figure

from skills import spatial as quat
from skills.cli import make_parser, run_main, write_output
from skills.dmp import CartesianDMP
from skills.dmp.batch import batch_rollout
from skills.file_arguments import output_file
from skills.fileio import atomic_write

N_SAMPLES = 1000
DURATION = 2.0
N_BASIS = 15
BATCH = 1000
SEED = 7
GOALS = {"fit_speedup": 10.0, "rollout_speedup": 5.0, "batch_throughput_ratio": 200.0}


def demonstration(seed: int = SEED) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times (s), positions (m) and quaternions (w-x-y-z) of the benchmark demonstration."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, DURATION, N_SAMPLES)
    s = t / DURATION
    profile = quat.minimum_jerk(s)
    start, goal = np.array([0.5, 0.0, 0.4]), np.array([0.6, 0.15, 0.25])
    bumps = np.zeros((N_SAMPLES, 3))
    for _ in range(4):
        centre, width = rng.uniform(0.15, 0.85), rng.uniform(0.06, 0.15)
        bumps += (
            rng.normal(scale=0.03, size=3) * np.exp(-0.5 * ((s - centre) / width) ** 2)[:, None]
        )
    position = start + np.outer(profile, goal - start) + bumps * (np.sin(np.pi * s) ** 2)[:, None]
    wobble = np.sin(2 * np.pi * s) * np.sin(np.pi * s)
    rotation = np.outer(profile, [0.0, 0.4, 0.6]) + 0.15 * np.outer(wobble, [1.0, 0.5, -0.3])
    down = quat.from_rotation_vector([np.pi, 0.0, 0.0])
    return (
        t,
        position,
        quat.make_continuous(quat.multiply(quat.from_rotation_vector(rotation), down)),
    )


def interleaved_medians(
    functions: dict[str, tuple[Callable[[], Any], int]], rounds: int
) -> dict[str, float]:
    """Median wall time per call (s) of each function, timed in alternation.

    Every function is called once to warm up; then each round times every function in turn
    (``number`` calls, averaged), so that a change of machine load hits all of them alike.

    Args:
        functions: name -> (function, number of calls per round).
        rounds: rounds to take the median over.
    """
    for function, _ in functions.values():
        function()
    samples: dict[str, list[float]] = {name: [] for name in functions}
    for _ in range(rounds):
        for name, (function, number) in functions.items():
            start = time.perf_counter()
            for _ in range(number):
                function()
            samples[name].append((time.perf_counter() - start) / number)
    return {name: float(np.median(values)) for name, values in samples.items()}


def errors(
    position: np.ndarray, quaternion: np.ndarray, reference_p: np.ndarray, reference_q: np.ndarray
) -> dict[str, float]:
    """Mean and max position (mm) and orientation (degrees) error against the demonstration."""
    distance = np.linalg.norm(position - reference_p, axis=1) * 1e3
    angle = np.degrees(quat.angle_between(quaternion, reference_q))
    return {
        "position_mm_mean": float(distance.mean()),
        "position_mm_max": float(distance.max()),
        "orientation_deg_mean": float(angle.mean()),
        "orientation_deg_max": float(angle.max()),
    }


class Peer:
    """movement_primitives' CartesianDMP configured like ours (state: x, y, z, qw, qx, qy, qz)."""

    def __init__(self, t: np.ndarray, position: np.ndarray, quaternion: np.ndarray) -> None:
        from movement_primitives.dmp import CartesianDMP as PeerDMP

        self._class = PeerDMP
        self.t = t
        self.dt = float(t[1] - t[0])
        self.states = np.hstack((position, quaternion))

    def fit(self, n_basis: int) -> Any:
        dmp = self._class(
            execution_time=float(self.t[-1]), dt=self.dt, n_weights_per_dim=n_basis, int_dt=self.dt
        )
        dmp.imitate(self.t, self.states)
        dmp.configure(start_y=self.states[0], goal_y=self.states[-1])
        return dmp

    def rollout(self, dmp: Any) -> tuple[np.ndarray, np.ndarray]:
        """Positions and quaternions at the demonstration's times (the peer adds a sample)."""
        times, states = dmp.open_loop()
        n = len(self.t)
        if not np.allclose(times[:n], self.t, atol=1e-9):
            raise RuntimeError("the peer's rollout times do not match the demonstration")
        return states[:n, :3], states[:n, 3:]


def batch_functions(
    dmp: CartesianDMP, dt: float, dtype: torch.dtype, device: str
) -> tuple[Callable[[], None], Callable[[], None]]:
    """Forward-only and forward + backward passes of ``batch_rollout`` at B = BATCH."""
    rng = np.random.default_rng(SEED)
    weights = dmp.weights[None] + rng.normal(scale=0.01, size=(BATCH, *dmp.weights.shape))
    tensor = torch.tensor(weights, dtype=dtype, device=device)

    def forward() -> None:
        with torch.no_grad():
            _, p, _ = batch_rollout(dmp, tensor, dt)
            p.sum().item()

    def backward() -> None:
        w = tensor.clone().requires_grad_(True)
        _, p, q = batch_rollout(dmp, w, dt)
        (p.square().sum() + q.sum()).backward()

    return forward, backward


def basis_sweep(
    t: np.ndarray, position: np.ndarray, quaternion: np.ndarray, peer: Peer, counts: list[int]
) -> list[dict[str, Any]]:
    """Reproduction errors of both libraries for each number of basis functions."""
    dt = float(t[1] - t[0])
    rows = []
    for n in counts:
        _, p, q = CartesianDMP.fit(t, position, quaternion, n_basis=n, cutoff_hz=None).rollout(dt)
        peer_p, peer_q = peer.rollout(peer.fit(n))
        rows.append(
            {
                "n_basis": n,
                "ours": errors(p, q, position, quaternion),
                "peer": errors(peer_p, peer_q, position, quaternion),
            }
        )
    return rows


def plot(rows: list[dict[str, Any]], path: Path) -> None:
    """Mean reproduction errors against the number of basis functions, as a PNG (Agg canvas)."""
    counts = [row["n_basis"] for row in rows]
    figure = Figure(figsize=(10, 4))
    axes = figure.subplots(1, 2)
    for axis, key, label in (
        (axes[0], "position_mm_mean", "mean position error (mm)"),
        (axes[1], "orientation_deg_mean", "mean orientation error (deg)"),
    ):
        for library, style in (("ours", "o-"), ("peer", "s--")):
            name = "skills.dmp" if library == "ours" else "movement_primitives"
            axis.semilogy(counts, [row[library][key] for row in rows], style, label=name)
        axis.set_xlabel("basis functions per dimension")
        axis.set_ylabel(label)
        axis.grid(True, which="both", alpha=0.3)
        axis.legend()
    figure.suptitle("Reproduction error of a 1000-sample demonstration")
    figure.tight_layout()
    atomic_write(path, lambda handle: figure.savefig(handle, format="png", dpi=120))


def goal_rows(report: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Each goal with its target, the measured figure and whether it held."""
    ours, peer = report["reproduction"]["ours"], report["reproduction"]["peer"]
    accuracy = all(ours[key] <= peer[key] for key in ours)
    goals: dict[str, dict[str, Any]] = {
        "reproduction_no_worse_than_peer": {
            "target": "every error <= the peer's",
            "measured": {key: [ours[key], peer[key]] for key in ours},
            "met": accuracy,
        }
    }
    for name, target in GOALS.items():
        measured = report["ratios"][name]
        goals[name] = {"target": target, "measured": measured, "met": measured >= target}
    return goals


def print_table(report: dict[str, Any]) -> None:
    ours, peer, ratios = report["ours"], report["peer"], report["ratios"]
    rows = [
        ("fit (ms)", ours["fit_s"] * 1e3, peer["fit_s"] * 1e3, ratios["fit_speedup"]),
        ("single rollout (ms)", ours["rollout_s"] * 1e3, peer["rollout_s"] * 1e3,
         ratios["rollout_speedup"]),
        (f"rollouts/s (B={BATCH}, float64)", ours["batch_float64"]["rollouts_per_s"],
         1.0 / peer["rollout_s"], ratios["batch_throughput_ratio"]),
        (f"rollouts/s (B={BATCH}, float32)", ours["batch_float32"]["rollouts_per_s"],
         1.0 / peer["rollout_s"], ours["batch_float32"]["rollouts_per_s"] * peer["rollout_s"]),
        ("rollouts/s fwd+bwd (float64)", ours["batch_float64"]["rollouts_per_s_with_gradient"],
         float("nan"), float("nan")),
    ]  # fmt: skip
    for key, value in report["reproduction"]["ours"].items():
        other = report["reproduction"]["peer"][key]
        rows.append((key.replace("_", " "), value, other, other / value))
    print(f"{'measure':34s} {'skills.dmp':>14s} {'peer':>14s} {'advantage':>12s}")
    for name, value, other, ratio in rows:
        if np.isnan(other):
            print(f"{name:34s} {value:14.4g} {'-':>14s} {'-':>12s}")
        else:
            print(f"{name:34s} {value:14.4g} {other:14.4g} {ratio:11.1f}x")
    print(f"single step() call (us)            {ours['step_us']:14.1f}")
    print()
    print(f"{'n_basis':>7s} {'ours mm':>10s} {'peer mm':>10s} {'ours deg':>10s} {'peer deg':>10s}")
    for row in report["basis_sweep"]:
        print(
            f"{row['n_basis']:7d} {row['ours']['position_mm_mean']:10.4f} "
            f"{row['peer']['position_mm_mean']:10.4f} {row['ours']['orientation_deg_mean']:10.5f} "
            f"{row['peer']['orientation_deg_mean']:10.5f}"
        )
    print()
    for name, goal in report["goals"].items():
        print(f"goal {name}: {'met' if goal['met'] else 'MISSED'}")


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Run the benchmark, print a table and write the JSON file (and the PNG beside it)."""
    parser = make_parser("benchmarks.dmp_peers", __doc__)
    parser.add_argument("--quick", action="store_true", help="fewer repeats and basis counts")
    parser.add_argument("--json", type=output_file(".json"), required=True, help="output JSON file")
    args = parser.parse_args(argv)
    rounds = 3 if args.quick else 9
    counts = [3, 5, 10, 15, 20, 30] if args.quick else list(range(3, 31))
    torch.set_num_threads(1)

    t, position, quaternion = demonstration()
    dt = float(t[1] - t[0])
    peer = Peer(t, position, quaternion)
    dmp = CartesianDMP.fit(t, position, quaternion, n_basis=N_BASIS, cutoff_hz=None)
    peer_dmp = peer.fit(N_BASIS)
    state = dmp.begin()
    forward64, backward64 = batch_functions(dmp, dt, torch.float64, "cpu")
    forward32, _ = batch_functions(dmp, dt, torch.float32, "cpu")
    functions = {
        "ours_fit": (
            lambda: CartesianDMP.fit(t, position, quaternion, n_basis=N_BASIS, cutoff_hz=None),
            20,
        ),
        "peer_fit": (lambda: peer.fit(N_BASIS), 1),
        "ours_rollout": (lambda: dmp.rollout(dt), 10),
        "peer_rollout": (lambda: peer.rollout(peer_dmp), 1),
        "ours_step": (lambda: dmp.step(state, 1e-3), 200),
        "batch_float64": (forward64, 1),
        "batch_float32": (forward32, 1),
    }
    if torch.cuda.is_available():
        functions["batch_float32_cuda"] = (batch_functions(dmp, dt, torch.float32, "cuda")[0], 3)
    medians = interleaved_medians(functions, rounds)
    medians["batch_float64_gradient"] = interleaved_medians({"b": (backward64, 1)}, 3)["b"]
    ours: dict[str, Any] = {
        "fit_s": medians["ours_fit"],
        "rollout_s": medians["ours_rollout"],
        "step_us": medians["ours_step"] * 1e6,
    }
    for name in ("batch_float64", "batch_float32", "batch_float32_cuda"):
        if name in medians:
            ours[name] = {"batch_s": medians[name], "rollouts_per_s": BATCH / medians[name]}
    ours["batch_float64"]["rollouts_per_s_with_gradient"] = (
        BATCH / medians["batch_float64_gradient"]
    )
    peer_result = {"fit_s": medians["peer_fit"], "rollout_s": medians["peer_rollout"]}
    _, p, q = dmp.rollout(dt)
    peer_p, peer_q = peer.rollout(peer_dmp)
    report: dict[str, Any] = {
        "benchmark": "dmp_peers",
        "machine": {
            "python": platform.python_version(),
            "processor": platform.machine(),
            "torch": torch.__version__,
            "torch_threads": torch.get_num_threads(),
            "cuda": torch.cuda.is_available(),
            "load_average_1min_at_end": os.getloadavg()[0],
        },
        "config": {
            "n_samples": N_SAMPLES,
            "duration_s": DURATION,
            "dt_s": dt,
            "n_basis": N_BASIS,
            "batch": BATCH,
            "seed": SEED,
            "rounds": rounds,
            "quick": args.quick,
            "peer": "movement_primitives.dmp.CartesianDMP, int_dt = dt, rk4-cython + cython",
        },
        "ours": ours,
        "peer": peer_result,
        "reproduction": {
            "ours": errors(p, q, position, quaternion),
            "peer": errors(peer_p, peer_q, position, quaternion),
        },
        "ratios": {
            "fit_speedup": peer_result["fit_s"] / ours["fit_s"],
            "rollout_speedup": peer_result["rollout_s"] / ours["rollout_s"],
            "batch_throughput_ratio": ours["batch_float64"]["rollouts_per_s"]
            * peer_result["rollout_s"],
        },
        "basis_sweep": basis_sweep(t, position, quaternion, peer, counts),
    }
    report["goals"] = goal_rows(report)
    print_table(report)
    write_output(args.json, json.dumps(report, indent=2) + "\n")
    plot(report["basis_sweep"], args.json.with_suffix(".png"))
    return report


if __name__ == "__main__":
    sys.exit(run_main(main))
