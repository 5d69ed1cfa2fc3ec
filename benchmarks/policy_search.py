"""Policy search over DMP weights on the via-point task, next to the reference ``cma`` package.

The via-point task of the DMP + black-box optimisation literature (Stulp and Sigaud 2013,
"Robot skill learning: from reinforcement learning to evolution strategies"; the demo task of
the published system's DMP library), exactly as run here:

- Demonstration: the minimum-jerk movement ``y(t) = y₀ + (g - y₀)(10 s³ - 15 s⁴ + 6 s⁵)``,
  ``s = t / 0.5``, over 0.5 s from ``y₀ = 0`` to ``g = 1`` (1-D) and from (0, 0) to (1, 1)
  (2-D), sampled every 10 ms (51 samples).
- DMP: :mod:`skills.dmp` (``HOFFMANN2009``, α = 25, β = α / 4, α_x = ln 100, 10 basis functions
  per dimension, overlap 0.5), fitted to the demonstration by :meth:`CartesianDMP.fit` and rolled
  out open loop from rest with dt = 10 ms over τ = 0.5 s
  (:class:`optimisation.evaluation.PositionRollout`); ``θ`` has 10 (1-D) or 20 (2-D) weights.
- Cost of a rollout: ``J = max(0, |y(0.3 s) - v| - 0.1) + 10⁻⁵ · mean_t |ÿ_t|²`` (m and
  m²/s⁴), via-point ``v = 0.3`` (1-D) and ``(0.3, 0.9)`` (2-D) with a radius of 0.1, ``ÿ`` from
  second differences. The fitted DMP passes 0.38 (1-D) and 0.44 (2-D) from the via-point.
- Search: ``N(θ_fit, σ² I)`` with the broad ``σ = 1`` (the size of the movement), 10 samples per
  update, 40 updates, seeds 0-9; the cost after k updates is the cost of the distribution's mean
  after k updates (not the best sample so far), the median over the seeds.
- Methods: PI-BB (eliteness h = 10, covariance decay 0.9 per update), CMA-ES (λ = 10, the
  tutorial's defaults), PoWER (pool of the 10 best, h = 10, decay 0.9) and gradient descent
  (Adam on the mean, learning rate 0.3, one differentiable rollout per update; deterministic,
  so all seeds agree).
- Reference: ``cma.CMAEvolutionStrategy`` (the ``cma`` package) from the same ``θ_fit`` and
  ``σ``, population 10, on the same cost; for it and for our CMA-ES, the number of cost
  evaluations (10 per update) until the mean's cost first falls to 10 % of the initial cost,
  median over the seeds (null when not reached within 40 updates).
- Wall-clock: ``optimisation.loop.optimise`` for 40 updates (sampling, rollouts, costs,
  update and the mean's evaluation at every update; nothing written to disk), one torch thread,
  the median over the seeds.

Goals: 10 % of the initial cost within 10 updates (median), 40 updates in under 0.2 s.

Measured (this 2-core machine, torch 2.13 CPU, one thread; cost of the mean / initial cost,
median of 10 seeds; wall-clock of 40 updates; cost evaluations to 10 %):

| task | method | @0 | @5 | @10 | @40 | 40 updates | evaluations to 10 % |
| --- | --- | --- | --- | --- | --- | --- | --- |
| 1-D (J₀ 0.2852) | PI-BB, decay | 1 | 0.110 | 0.049 | 0.024 | 0.016 s | 60 |
| | CMA-ES | 1 | 0.141 | 0.072 | 0.024 | 0.033 s | 60 |
| | PoWER | 1 | 0.095 | 0.047 | 0.024 | 0.022 s | 50 |
| | Adam | 1 | 0.355 | 0.084 | 0.021 | 0.031 s | 9 (with gradients) |
| | ``cma`` package | 1 | 0.111 | 0.073 | 0.023 | — | 65 |
| 2-D (J₀ 0.3457) | PI-BB, decay | 1 | 0.397 | 0.076 | 0.029 | 0.021 s | 85 |
| | CMA-ES | 1 | 0.412 | **0.108** | 0.068 | 0.033 s | 90 |
| | PoWER | 1 | 0.452 | 0.080 | 0.033 | 0.025 s | 90 |
| | Adam | 1 | 0.311 | 0.082 | 0.025 | 0.032 s | 8 (with gradients) |
| | ``cma`` package | 1 | 0.300 | 0.117 | 0.047 | — | 95 |

The time goal holds everywhere (6-12× under 0.2 s); the 10 %-in-10-updates goal holds for all
methods but CMA-ES on the 2-D task (10.8 %; the reference ``cma`` package reaches 11.7 % there,
so our CMA-ES matches it). The settings were chosen by small sweeps on this task, and the goal
depends on them: σ from {0.2, 0.5, 1, 2} (with σ = 0.2 the samplers are at 28-71 % after 10
updates), the decay from {0.8, 0.85, 0.9, 0.95}, Adam's rate from {0.02 ... 0.5}, and the
acceleration weight: with 10⁻⁴ (whose optimum is 1 % / 4.5 % of J₀) PI-BB, CMA-ES and PoWER
are at 44-60 % (1-D) and 82-101 % (2-D) of J₀ after 10 updates.

Usage: ``python -m benchmarks.policy_search [--quick] --json OUT.json`` (``--quick``: 3 seeds).
"""

from __future__ import annotations

import json
import math
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import cma
import numpy as np
import torch

from optimisation.costs import Acceleration, CompositeCost, ViaPoint
from optimisation.distributions import GaussianDistribution
from optimisation.evaluation import KinematicEvaluator, PositionRollout
from optimisation.gradient import Adam
from optimisation.loop import optimise
from optimisation.updaters import CMAES, PIBB, CovarianceRule, PoWER, Updater
from skills import spatial
from skills.cli import make_parser, run_main, write_output
from skills.file_arguments import output_file

DURATION = 0.5
DT = 0.01
N_BASIS = 10
VIA_TIME = 0.3
VIA_RADIUS = 0.1
ACCELERATION_WEIGHT = 1e-5
SIGMA = 1.0
SAMPLES = 10
UPDATES = 40
CHECKPOINTS = (0, 5, 10, 40)
SEEDS = tuple(range(10))
QUICK_SEEDS = (0, 1, 2)
GOALS = {"fraction_after_10_updates": 0.1, "seconds_for_40_updates": 0.2}
VIA_POINTS = {"1d": [0.3], "2d": [0.3, 0.9]}
METHODS: dict[str, Callable[[], Updater]] = {
    "pibb_decay": lambda: PIBB(eliteness=10.0, covariance=CovarianceRule("decay", decay=0.9)),
    "cmaes": CMAES,
    "power": lambda: PoWER(n_best=10, eliteness=10.0, covariance=CovarianceRule("decay", 0.9)),
    "gradient_adam": lambda: Adam(learning_rate=0.3),
}


@dataclass(frozen=True)
class ViaPointTask:
    """One via-point task: the evaluator and the fitted weights."""

    name: str
    evaluator: KinematicEvaluator
    initial: torch.Tensor

    def cost(self, theta: np.ndarray) -> float:
        """Total cost of one weight vector (numpy in, float out: for the ``cma`` package)."""
        with torch.no_grad():
            evaluation = self.evaluator(torch.as_tensor(theta, dtype=torch.float64)[None], [0])
        return float(evaluation.costs.total[0])


def via_point_task(name: str) -> ViaPointTask:
    """The 1-D (``"1d"``) or 2-D (``"2d"``) task of the module docstring."""
    point = VIA_POINTS[name]
    t = np.arange(round(DURATION / DT) + 1) * DT
    s = t / DURATION
    profile = spatial.minimum_jerk(s)
    demonstration = np.outer(profile, np.ones(len(point)))
    rollout, initial = PositionRollout.fit(t, demonstration, N_BASIS, DT)
    cost = CompositeCost(
        {
            "via_point": (1.0, ViaPoint(point, VIA_TIME, VIA_RADIUS)),
            "acceleration": (ACCELERATION_WEIGHT, Acceleration()),
        }
    )
    return ViaPointTask(name, KinematicEvaluator(rollout, cost), initial)


def evaluations_to(costs: list[float], threshold: float, per_update: int) -> int | None:
    """Cost evaluations until ``costs`` (one per update, index 0 = initial) reach the threshold."""
    for k, value in enumerate(costs):
        if value <= threshold:
            return k * per_update
    return None


def run_method(task: ViaPointTask, method: str, seed: int) -> dict[str, Any]:
    """One seeded run of 40 updates: costs of the mean and wall-clock."""
    distribution = GaussianDistribution.isotropic(task.initial, SIGMA)
    updater = METHODS[method]()
    started = time.perf_counter()
    records = optimise(distribution, updater, task.evaluator, SAMPLES, UPDATES, seed)
    seconds = time.perf_counter() - started
    return {"costs": [r.mean_cost for r in records], "seconds": seconds}


def run_reference(task: ViaPointTask, seed: int) -> list[float]:
    """The ``cma`` package for 40 iterations: the cost of its mean before and after each."""
    strategy = cma.CMAEvolutionStrategy(
        task.initial.numpy(), SIGMA, {"popsize": SAMPLES, "seed": seed + 1, "verbose": -9}
    )
    costs = [task.cost(np.asarray(strategy.mean))]
    for _ in range(UPDATES):
        candidates = strategy.ask()
        strategy.tell(candidates, [task.cost(np.asarray(c)) for c in candidates])
        costs.append(task.cost(np.asarray(strategy.mean)))
    return costs


def median_or_none(values: list[int | None]) -> float | None:
    """Median of evaluation counts, a run that never reached counting as infinite; None if
    the median is infinite."""
    median = float(np.median([math.inf if v is None else v for v in values]))
    return None if math.isinf(median) else median


def benchmark(seeds: tuple[int, ...]) -> dict[str, Any]:
    """All tasks, methods and seeds; the figures of the module docstring."""
    report: dict[str, Any] = {}
    for name in VIA_POINTS:
        task = via_point_task(name)
        initial = task.cost(task.initial.numpy())
        threshold = GOALS["fraction_after_10_updates"] * initial
        methods: dict[str, Any] = {}
        for method in METHODS:
            runs = [run_method(task, method, seed) for seed in seeds]
            costs = np.array([r["costs"] for r in runs])
            methods[method] = {
                "median_cost": {str(k): float(np.median(costs[:, k])) for k in CHECKPOINTS},
                "median_fraction": {
                    str(k): float(np.median(costs[:, k]) / initial) for k in CHECKPOINTS
                },
                "median_seconds_40_updates": float(np.median([r["seconds"] for r in runs])),
                "median_evaluations_to_10_percent": median_or_none(
                    [
                        evaluations_to(list(c), threshold, 1 if method == "gradient_adam" else 10)
                        for c in costs
                    ]
                ),
            }
        reference = np.array([run_reference(task, seed) for seed in seeds])
        methods["cma_package"] = {
            "median_cost": {str(k): float(np.median(reference[:, k])) for k in CHECKPOINTS},
            "median_fraction": {
                str(k): float(np.median(reference[:, k]) / initial) for k in CHECKPOINTS
            },
            "median_evaluations_to_10_percent": median_or_none(
                [evaluations_to(list(c), threshold, SAMPLES) for c in reference]
            ),
        }
        report[name] = {"initial_cost": initial, "threshold": threshold, "methods": methods}
    return report


def goals_met(report: dict[str, Any]) -> dict[str, Any]:
    """Per task and method: 10 % within 10 updates, 40 updates under 0.2 s."""
    met: dict[str, Any] = {}
    for task, figures in report.items():
        for method, values in figures["methods"].items():
            if method == "cma_package":
                continue
            met[f"{task}/{method}"] = {
                "fraction_after_10_updates": values["median_fraction"]["10"]
                <= GOALS["fraction_after_10_updates"],
                "seconds_for_40_updates": values["median_seconds_40_updates"]
                < GOALS["seconds_for_40_updates"],
            }
    return met


def table(report: dict[str, Any]) -> str:
    """The human-readable table."""
    lines = []
    for task, figures in report.items():
        lines.append(
            f"{task}: initial cost {figures['initial_cost']:.4f}, 10 % = {figures['threshold']:.4f}"
        )
        lines.append(
            f"  {'method':<14} {'J/J0 @0':>8} {'@5':>7} {'@10':>7} {'@40':>7} "
            f"{'40 upd (s)':>11} {'evals to 10 %':>14}"
        )
        for method, values in figures["methods"].items():
            fraction = values["median_fraction"]
            seconds = values.get("median_seconds_40_updates")
            evals = values["median_evaluations_to_10_percent"]
            lines.append(
                f"  {method:<14} {fraction['0']:>8.3f} {fraction['5']:>7.3f} {fraction['10']:>7.3f}"
                f" {fraction['40']:>7.3f} {'-' if seconds is None else f'{seconds:.3f}':>11}"
                f" {'not reached' if evals is None else f'{evals:.0f}':>14}"
            )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Run the benchmark, print the table and write the JSON file."""
    parser = make_parser("benchmarks.policy_search", __doc__)
    parser.add_argument("--quick", action="store_true", help="3 seeds instead of 10")
    parser.add_argument("--json", type=output_file(".json"), required=True, help="output JSON file")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    seeds = QUICK_SEEDS if args.quick else SEEDS
    report = benchmark(seeds)
    output = {
        "benchmark": "policy_search",
        "quick": args.quick,
        "seeds": list(seeds),
        "machine": {"platform": platform.platform(), "torch": torch.__version__},
        "cma_version": cma.__version__,
        "goals": GOALS,
        "tasks": report,
        "goals_met": goals_met(report),
    }
    print(table(report))
    for key, met in output["goals_met"].items():
        print(f"  {key}: {met}")
    write_output(args.json, json.dumps(output, indent=2) + "\n")
    return output


if __name__ == "__main__":
    sys.exit(run_main(main))
