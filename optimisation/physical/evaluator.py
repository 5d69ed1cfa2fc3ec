"""The physical mode of evaluation: costs of grasp episodes run in parallel worker processes.

The cost comes from the simulated TCP path of the DMP run (step 2 of
:mod:`optimisation.physical.episode`; 1 kHz, sampled every ``dt`` from the start, so the finite
differences of :mod:`optimisation.costs` see the same grid as a kinematic rollout) and from the
task outcome: the ``failure`` component is ``weight × (1 - success)``.
Episodes run in parallel worker processes, each rollout a task of the evaluator's backend
(:func:`hybrid_env.execution.make_backend`: the local process pool, whose workers ignore Ctrl-C
and die with the main process, or Ray; each worker kept for the evaluator's life);
every episode builds its own env, so a result depends only on the weights and the seed,
whichever process runs it.

Measured (iiwa 14, block seed 0, acceleration + 1000 × deviation + failure, PI-BB with
eliteness 10 and σ = 1 in the published forcing-term units (6.4 mm per weight) decaying by 0.9
per update, all six weight rows, 10 samples per update, 10 updates, 2 worker processes on this
2-core machine; acceleration = the mean squared TCP acceleration (m²/s⁴) on the learning
layout, deviation = the largest distance of the TCP path from the demonstration on it, success
over 20 seeded episodes with the feeder moved by up to ±2 cm):

| grasp DMP | acceleration | largest deviation | success | run |
| --- | --- | --- | --- | --- |
| recorded (``configs/dmps/iiwa14/grasp.npz``, 4.55 s), initial | 0.0109 | 1.23 mm | 20/20 | |
| recorded, after 10 updates | 0.0107 (-2 %) | 1.21 mm | 20/20 | 4 min |
| synthetic 10 cm, 1 s min-jerk approach, initial | 0.1455 | 4.75 mm | 20/20 | |
| synthetic, after 10 updates | 0.1235 (-15 %) | 4.46 mm | 20/20 | 2 min |

Reproduced by ``python -m scripts.optimise_dmp configs/optimisation/grasp_physical.yaml`` and
``... configs/optimisation/grasp_physical_synthetic.yaml`` (the before/after table is printed
and written to ``<output>/summary.json``). As in the published experiment, σ = 1 keeps the
optimised DMP close to the demonstration and changes it little.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import torch

from hybrid_env.execution import DEFAULT_BACKEND, Backend, BackendSpec, make_backend
from hybrid_env.robot import Robot
from optimisation.costs import Acceleration, CompositeCost, CostBreakdown, Deviation, Trajectory
from optimisation.distributions import DTYPE
from optimisation.errors import EvaluationError, check_count, check_non_negative
from optimisation.evaluation import Evaluation, WeightLayout
from optimisation.physical.episode import EpisodeResult, run_episode
from optimisation.physical.task import GraspTask
from optimisation.physical.work_cell import start_configuration
from skills.dmp import CartesianDMP

_WORKER: dict[str, Any] = {}
"""Per-process state of a worker: the DMP, the task and the start configuration."""


def _initialise_worker(dmp: CartesianDMP, task: GraspTask, start: np.ndarray) -> None:
    torch.set_num_threads(1)
    _WORKER.update(dmp=dmp, task=task, start=start)


def _worker_episode(job: tuple[np.ndarray, int]) -> EpisodeResult:
    weights, seed = job
    return run_episode(_WORKER["dmp"], weights, seed, _WORKER["task"], _WORKER["start"])


class PhysicalEvaluator:
    """The physical mode: costs of grasp episodes in the simulated work cell (see the module).

    Args:
        dmp: the grasp DMP; the layout's fixed rows and the DMP's gains come from it.
        layout: the searched weight rows.
        task: the episode settings.
        cost: the weighted cost of the TCP path (acceleration, deviation, ...).
        failure_weight: weight of the ``failure`` component ``1 - success`` (0: not reported).
        deviation: if given, its largest distance per episode is the metric ``max_deviation``.
        workers: worker processes (tasks at a time on Ray); 0 runs the episodes in this
            process.
        backend: where the worker processes run (the local process pool, or Ray).

    Metrics per sample: ``success``, ``reached`` (0/1), ``rise`` (m) and ``max_deviation`` (m).
    Use it as a context manager (or call :meth:`close`) to stop the workers.
    """

    def __init__(
        self,
        dmp: CartesianDMP,
        layout: WeightLayout,
        task: GraspTask,
        cost: CompositeCost,
        *,
        failure_weight: float = 0.0,
        deviation: Deviation | None = None,
        workers: int = 2,
        backend: BackendSpec = DEFAULT_BACKEND,
    ) -> None:
        self.dmp = dmp
        self.layout = layout
        self.task = task
        self.cost = cost
        self.failure_weight = check_non_negative("failure_weight", failure_weight, EvaluationError)
        self.deviation = deviation
        self.workers = check_count("workers", workers, EvaluationError, minimum=0)
        self.backend = backend
        self.start = start_configuration(task, Robot(task.robot))
        self._pool: Backend | None = None

    @property
    def size(self) -> int:
        """``P``."""
        return self.layout.size

    def with_task(self, **changes: Any) -> PhysicalEvaluator:
        """The same evaluator for a changed task (e.g. another ``pick_offset``); its own pool."""
        return PhysicalEvaluator(
            self.dmp,
            self.layout,
            replace(self.task, **changes),
            self.cost,
            failure_weight=self.failure_weight,
            deviation=self.deviation,
            workers=self.workers,
            backend=self.backend,
        )

    def episodes(self, samples: torch.Tensor, seeds: Sequence[int]) -> list[EpisodeResult]:
        """Run one episode per sample (B, P) with its seed, in parallel.

        Raises:
            EvaluationError: a seed count that does not match, or an episode that failed.
        """
        theta = self.layout.check(torch.as_tensor(samples, dtype=DTYPE).detach())
        if len(seeds) != theta.shape[0]:
            raise EvaluationError(f"{theta.shape[0]} samples need as many seeds, got {len(seeds)}")
        weights = [self.layout.weights(row) for row in theta]
        try:
            if self.workers == 0:
                return [
                    run_episode(self.dmp, w, int(s), self.task, self.start)
                    for w, s in zip(weights, seeds, strict=True)
                ]
            return self._in_workers(weights, [int(s) for s in seeds])
        except Exception as exc:
            raise EvaluationError(f"a grasp episode failed (seeds {list(seeds)}): {exc}") from exc

    def _in_workers(self, weights: list[np.ndarray], seeds: list[int]) -> list[EpisodeResult]:
        """The episodes run in the worker processes, in order; the first error (in order) is
        raised once all have ended."""
        if self._pool is None:
            self._pool = make_backend(
                self.backend,
                self.workers,
                tasks_per_process=None,
                initializer=_initialise_worker,
                initargs=(self.dmp, self.task, self.start),
            )
        ids = [self._pool.submit(_worker_episode, job) for job in zip(weights, seeds, strict=True)]
        outcomes = {}
        while self._pool.busy:
            outcomes.update((outcome.task_id, outcome) for outcome in self._pool.finished(None))
        for task_id in ids:
            if outcomes[task_id].error is not None:
                raise outcomes[task_id].error
        return [outcomes[task_id].value for task_id in ids]

    def evaluate_episodes(self, results: Sequence[EpisodeResult]) -> Evaluation:
        """Cost components and metrics of finished episodes."""
        breakdowns, deviations = [], []
        for result in results:
            trajectory = Trajectory(
                self.task.dt,
                torch.as_tensor(result.tcp_positions, dtype=DTYPE)[None],
                torch.as_tensor(result.tcp_quaternions, dtype=DTYPE)[None],
            )
            breakdowns.append(self.cost(trajectory))
            if self.deviation is not None:
                deviations.append(float(self.deviation.distances(trajectory).max()))
        components = {
            name: torch.cat([b.components[name] for b in breakdowns]) for name in self.cost.names
        }
        success = torch.tensor([float(r.success) for r in results], dtype=DTYPE)
        if self.failure_weight > 0.0:
            components["failure"] = self.failure_weight * (1.0 - success)
        metrics = {
            "success": success,
            "reached": torch.tensor([float(r.reached) for r in results], dtype=DTYPE),
            "rise": torch.tensor([r.rise for r in results], dtype=DTYPE),
        }
        if self.deviation is not None:
            metrics["max_deviation"] = torch.tensor(deviations, dtype=DTYPE)
        return Evaluation(CostBreakdown(components), metrics)

    def __call__(self, samples: torch.Tensor, seeds: Sequence[int]) -> Evaluation:
        """Costs and metrics of one grasp episode per sample (not differentiable).

        Raises:
            EvaluationError: samples that require gradients, or a failed episode.
        """
        if isinstance(samples, torch.Tensor) and samples.requires_grad:
            raise EvaluationError("physical episodes are not differentiable")
        return self.evaluate_episodes(self.episodes(samples, seeds))

    def close(self) -> None:
        """Stop the worker processes."""
        if self._pool is not None:
            self._pool.close()
            self._pool = None

    def __enter__(self) -> PhysicalEvaluator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass(frozen=True)
class GraspMeasurement:
    """Figures of one weight vector over seeded grasp episodes.

    Attributes:
        acceleration: mean over the episodes of the TCP's mean squared acceleration (m²/s⁴).
        max_deviation: largest distance (m) of the TCP path from the demonstration.
        successes: episodes in which the block rose with the gripper.
        episodes: episodes run.
    """

    acceleration: float
    max_deviation: float
    successes: int
    episodes: int


def measure(
    evaluator: PhysicalEvaluator, theta: torch.Tensor, seeds: Sequence[int]
) -> GraspMeasurement:
    """Run ``theta`` (P,) once per seed and summarise (acceleration unweighted)."""
    results = evaluator.episodes(
        torch.as_tensor(theta, dtype=DTYPE)[None].repeat(len(seeds), 1), seeds
    )
    acceleration = Acceleration()
    values = [
        float(acceleration(Trajectory(evaluator.task.dt, torch.as_tensor(r.tcp_positions)[None])))
        for r in results
    ]
    evaluation = evaluator.evaluate_episodes(results)
    deviation = evaluation.metrics.get("max_deviation")
    return GraspMeasurement(
        acceleration=float(np.mean(values)),
        max_deviation=math.nan if deviation is None else float(deviation.max()),
        successes=sum(r.success for r in results),
        episodes=len(results),
    )
