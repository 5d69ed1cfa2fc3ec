"""The update loop of policy search, in memory.

One update draws ``B`` samples from the current distribution (:meth:`Updater.propose`, from a
``torch.Generator``), draws one episode seed per sample (from a ``numpy.random.Generator``; the
physical mode seeds its episodes with them), scores them (:class:`Evaluator`), updates the
distribution and finally scores the new mean, which gives the learning curve. A differentiable
updater (:class:`optimisation.gradient.Adam`) gets the gradient of the summed total cost with
respect to its samples.

:func:`optimise` runs the loop in memory (the benchmarks);
:class:`~optimisation.session.LearningSession` runs the same steps (:func:`initial_record`,
:func:`next_record`) in a folder.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from optimisation.costs import CostBreakdown
from optimisation.distributions import DTYPE, GaussianDistribution
from optimisation.errors import SessionError, WeightShapeError, check_count
from optimisation.evaluation import Evaluation, Evaluator
from optimisation.records import UpdateRecord
from optimisation.updaters.base import Updater

SEED_BOUND = 2**31 - 1
"""Episode seeds are drawn from [0, SEED_BOUND)."""


def _evaluate(
    evaluator: Evaluator, samples: torch.Tensor, seeds: np.ndarray, gradient: bool
) -> tuple[Evaluation, torch.Tensor | None]:
    if not gradient:
        with torch.no_grad():
            return evaluator(samples, seeds.tolist()), None
    leaf = samples.detach().clone().requires_grad_(True)
    evaluation = evaluator(leaf, seeds.tolist())
    (grad,) = torch.autograd.grad(evaluation.costs.total.sum(), leaf)
    return evaluation, grad


def _detached(evaluation: Evaluation) -> tuple[CostBreakdown, dict[str, torch.Tensor]]:
    metrics = {name: value.detach() for name, value in evaluation.metrics.items()}
    return evaluation.costs.detached(), metrics


def _score_mean(
    evaluator: Evaluator, distribution: GaussianDistribution, rng: np.random.Generator
) -> tuple[CostBreakdown, dict[str, torch.Tensor]]:
    seeds = rng.integers(0, SEED_BOUND, size=1)
    evaluation, _ = _evaluate(evaluator, distribution.mean[None], seeds, gradient=False)
    return _detached(evaluation)


def initial_record(
    distribution: GaussianDistribution,
    updater: Updater,
    evaluator: Evaluator,
    generator: torch.Generator,
    rng: np.random.Generator,
) -> UpdateRecord:
    """Record 0: the initial distribution and state, and the cost of its mean.

    Raises:
        WeightShapeError: the distribution's size differs from the evaluator's.
    """
    if distribution.size != evaluator.size:
        raise WeightShapeError(
            f"the distribution has {distribution.size} weights, the evaluator expects "
            f"{evaluator.size}"
        )
    mean_costs, mean_metrics = _score_mean(evaluator, distribution, rng)
    empty = torch.zeros(0, dtype=DTYPE)
    return UpdateRecord(
        index=0,
        distribution=distribution,
        state=updater.initial_state(distribution),
        samples=torch.zeros(0, distribution.size, dtype=DTYPE),
        seeds=np.zeros(0, dtype=np.int64),
        costs=CostBreakdown({name: empty for name in mean_costs.components}),
        metrics={name: empty for name in mean_metrics},
        weights=empty,
        mean_costs=mean_costs,
        mean_metrics=mean_metrics,
        torch_rng=generator.get_state(),
        numpy_rng=rng.bit_generator.state,
    )


def next_record(
    previous: UpdateRecord,
    updater: Updater,
    evaluator: Evaluator,
    samples_per_update: int,
    generator: torch.Generator,
    rng: np.random.Generator,
) -> UpdateRecord:
    """One update after ``previous`` (see the module docstring)."""
    distribution = previous.distribution
    samples = updater.propose(distribution, previous.state, samples_per_update, generator)
    seeds = rng.integers(0, SEED_BOUND, size=samples.shape[0])
    evaluation, grad = _evaluate(evaluator, samples, seeds, updater.differentiable)
    costs, metrics = _detached(evaluation)
    result = updater.update(distribution, previous.state, samples.detach(), costs.total, grad)
    mean_costs, mean_metrics = _score_mean(evaluator, result.distribution, rng)
    return UpdateRecord(
        index=previous.index + 1,
        distribution=result.distribution,
        state=result.state,
        samples=samples.detach(),
        seeds=seeds.astype(np.int64),
        costs=costs,
        metrics=metrics,
        weights=result.weights,
        mean_costs=mean_costs,
        mean_metrics=mean_metrics,
        torch_rng=generator.get_state(),
        numpy_rng=rng.bit_generator.state,
    )


def generators(seed: int) -> tuple[torch.Generator, np.random.Generator]:
    """The session's torch and numpy generators for ``seed`` (an integer >= 0)."""
    check_count("seed", seed, SessionError, minimum=0)
    return torch.Generator().manual_seed(seed), np.random.default_rng(seed)


def optimise(
    distribution: GaussianDistribution,
    updater: Updater,
    evaluator: Evaluator,
    samples_per_update: int,
    updates: int,
    seed: int,
    on_update: Callable[[UpdateRecord], None] | None = None,
) -> list[UpdateRecord]:
    """Run ``updates`` updates in memory.

    Returns:
        The records 0 (initial) to ``updates``.
    """
    check_count("updates", updates, SessionError, minimum=0)
    generator, rng = generators(seed)
    records = [initial_record(distribution, updater, evaluator, generator, rng)]
    for _ in range(updates):
        records.append(
            next_record(records[-1], updater, evaluator, samples_per_update, generator, rng)
        )
        if on_update is not None:
            on_update(records[-1])
    return records
