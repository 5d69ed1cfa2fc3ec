"""CEM (Rubinstein's cross-entropy method): the maximum-likelihood Gaussian of the elites.

The mean and covariance of the ``round(ρ B)`` lowest-cost samples (the elites), each weighted
equally; the covariance moves by a :class:`~optimisation.updaters.covariance.CovarianceRule`
around the new mean.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import torch

from optimisation.distributions import GaussianDistribution
from optimisation.errors import UpdaterError, check_positive
from optimisation.updaters.base import BlackBoxUpdater, State, UpdateResult, check_batch
from optimisation.updaters.covariance import CovarianceRule


@dataclass(frozen=True)
class CEM(BlackBoxUpdater):
    """Cross-entropy method: the maximum-likelihood Gaussian of the elite samples.

    Attributes:
        elite_fraction: ``ρ`` in (0, 1]; ``max(1, round(ρ B))`` samples are elites.
        covariance: how the covariance moves; ``adapt`` with ``learning_rate`` 1 is the classic
            CEM (the elites' covariance around the new mean), whose variance collapses within
            a few updates at 10 samples; the default smooths it (``η = 0.2``, Kroese et al.
            2006, "The cross-entropy method for continuous multi-extremal optimization").

    Raises:
        UpdaterError: ``elite_fraction`` outside (0, 1].
    """

    name: ClassVar[str] = "cem"
    elite_fraction: float = 0.5
    covariance: CovarianceRule = field(
        default_factory=lambda: CovarianceRule(mode="adapt", learning_rate=0.2, min_sigma=1e-6)
    )

    def __post_init__(self) -> None:
        fraction = check_positive("elite_fraction", self.elite_fraction, UpdaterError)
        if fraction > 1.0:
            raise UpdaterError(f"elite_fraction must lie in (0, 1], got {fraction}")
        object.__setattr__(self, "elite_fraction", fraction)

    def update(
        self,
        distribution: GaussianDistribution,
        state: State,
        samples: torch.Tensor,
        costs: torch.Tensor,
        gradient: torch.Tensor | None = None,
    ) -> UpdateResult:
        """Mean and covariance of the elites (ties keep the sample order)."""
        samples, costs = check_batch(distribution, samples, costs)
        n_elite = max(1, round(self.elite_fraction * samples.shape[0]))
        elite = torch.argsort(costs, stable=True)[:n_elite]
        weights = torch.zeros_like(costs)
        weights[elite] = 1.0 / n_elite
        mean = weights @ samples
        moved = self.covariance.next(distribution, mean, samples, weights, mean)
        return UpdateResult(moved, {}, weights)
