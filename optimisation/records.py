"""The record of one update of a learning session, and the learning curve read from records.

Record 0 holds the initial distribution and the cost of its mean; record ``k`` the samples of
update ``k``, their costs and weights, the new distribution and state, the cost of the new mean
and the RNG states after it. :mod:`optimisation.session_files` stores them,
:mod:`optimisation.loop` makes them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from optimisation.costs import CostBreakdown
from optimisation.distributions import GaussianDistribution
from optimisation.updaters.base import State


@dataclass(frozen=True)
class UpdateRecord:
    """Everything about one update (index 0: the initial distribution, no samples).

    Attributes:
        index: 0 for the initial state, k for the k-th update.
        distribution: the distribution after this update.
        state: the updater's state after this update.
        samples: (B, P) the weight vectors evaluated in this update ((0, P) for index 0).
        seeds: (B,) their episode seeds.
        costs: their weighted cost components.
        metrics: their further per-rollout figures.
        weights: (B,) the weight each sample got in the new mean.
        mean_costs: cost components (1,) of the new distribution's mean.
        mean_metrics: further figures (1,) of the new mean.
        torch_rng: the torch generator's state after this update.
        numpy_rng: the numpy generator's ``bit_generator.state`` after this update.
    """

    index: int
    distribution: GaussianDistribution
    state: State
    samples: torch.Tensor
    seeds: np.ndarray
    costs: CostBreakdown
    metrics: Mapping[str, torch.Tensor]
    weights: torch.Tensor
    mean_costs: CostBreakdown
    mean_metrics: Mapping[str, torch.Tensor]
    torch_rng: torch.Tensor = field(repr=False)
    numpy_rng: dict[str, Any] = field(repr=False)

    @property
    def mean_cost(self) -> float:
        """Total cost of the new mean."""
        return float(self.mean_costs.total[0])


def learning_curve(records: Sequence[UpdateRecord]) -> dict[str, np.ndarray]:
    """Cost components and total of the mean after 0, 1, ... updates, each (len(records),)."""
    names = list(records[0].mean_costs.components)
    curve = {
        name: np.array([float(r.mean_costs.components[name][0]) for r in records]) for name in names
    }
    curve["total"] = np.array([r.mean_cost for r in records])
    return curve
