"""PoWER (Kober and Peters 2009, "Policy search for motor primitives in robotics").

The mean moves by the reward-weighted average of the explorations ``θ_k - μ`` of the ``n_best``
best samples seen so far (importance sampling over this and earlier updates), with the reward
``R_k = exp(-h Ĵ_k)`` of the costs normalised to [0, 1] over that pool; the covariance moves by a
:class:`~optimisation.updaters.covariance.CovarianceRule` around the old mean.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import torch

from optimisation.distributions import DTYPE, GaussianDistribution
from optimisation.errors import UpdaterError, check_count, check_positive
from optimisation.updaters.base import BlackBoxUpdater, State, UpdateResult, check_batch
from optimisation.updaters.covariance import CovarianceRule
from optimisation.updaters.pibb import pibb_weights


@dataclass(frozen=True)
class PoWER(BlackBoxUpdater):
    """PoWER: reward-weighted explorations of the best samples so far (importance sampling).

    The state keeps the ``n_best`` lowest-cost samples over all updates and their costs. An
    update pools them with the new samples, keeps the ``n_best`` best (ties keep the older
    sample), turns their costs into rewards ``R_k = exp(-h Ĵ_k)`` with ``Ĵ`` normalised to
    [0, 1] over the pool (the PI-BB transformation, :func:`pibb_weights`), and moves the mean
    by ``Σ_k R_k (θ_k - μ) / Σ_k R_k``. The covariance rule adapts around the old mean.

    Attributes:
        n_best: size of the importance-sampling pool (>= 1).
        eliteness: ``h`` > 0 of the reward transformation.
        covariance: how the covariance moves.

    Raises:
        UpdaterError: ``n_best`` < 1 or ``eliteness`` not > 0.
    """

    name: ClassVar[str] = "power"
    n_best: int = 10
    eliteness: float = 10.0
    covariance: CovarianceRule = field(default_factory=CovarianceRule)

    def __post_init__(self) -> None:
        object.__setattr__(self, "n_best", check_count("n_best", self.n_best, UpdaterError))
        object.__setattr__(
            self, "eliteness", check_positive("eliteness", self.eliteness, UpdaterError)
        )

    def initial_state(self, distribution: GaussianDistribution) -> State:
        """An empty pool."""
        return {
            "pool_samples": torch.zeros(0, distribution.size, dtype=DTYPE),
            "pool_costs": torch.zeros(0, dtype=DTYPE),
        }

    def update(
        self,
        distribution: GaussianDistribution,
        state: State,
        samples: torch.Tensor,
        costs: torch.Tensor,
        gradient: torch.Tensor | None = None,
    ) -> UpdateResult:
        """Pool, keep the best, reward-weight the explorations."""
        samples, costs = check_batch(distribution, samples, costs)
        pooled = torch.cat((state["pool_samples"], samples))
        pooled_costs = torch.cat((state["pool_costs"], costs))
        keep = torch.argsort(pooled_costs, stable=True)[: self.n_best]
        rewards = pibb_weights(pooled_costs[keep], self.eliteness)
        mean = distribution.mean
        new_mean = mean + rewards @ (pooled[keep] - mean)
        moved = self.covariance.next(distribution, new_mean, pooled[keep], rewards, mean)
        all_weights = torch.zeros_like(pooled_costs)
        all_weights[keep] = rewards
        next_state = {"pool_samples": pooled[keep], "pool_costs": pooled_costs[keep]}
        return UpdateResult(moved, next_state, all_weights[-samples.shape[0] :])
