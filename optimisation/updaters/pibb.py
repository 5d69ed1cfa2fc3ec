r"""PI-BB: reward-weighted averaging with the eliteness ``h``.

Stulp and Sigaud 2012, "Policy improvement methods: between black-box optimization and episodic
reinforcement learning"; the updater of the published system's DMP library:

.. math::

    P_k = \frac{\exp(-h (J_k - J_{\min}) / (J_{\max} - J_{\min}))}
               {\sum_j \exp(-h (J_j - J_{\min}) / (J_{\max} - J_{\min}))},
    \qquad \mu' = \sum_k P_k \theta_k .

The covariance then moves by a :class:`~optimisation.updaters.covariance.CovarianceRule` around
the old mean. The weights only rank and rescale costs, so a cost's units and offset do not
matter.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import torch

from optimisation.distributions import GaussianDistribution
from optimisation.errors import UpdaterError, check_positive
from optimisation.updaters.base import BlackBoxUpdater, State, UpdateResult, check_batch
from optimisation.updaters.covariance import CovarianceRule


def pibb_weights(costs: torch.Tensor, eliteness: float) -> torch.Tensor:
    r"""PI-BB weights ``P_k = exp(-h (J_k - J_min)/(J_max - J_min)) / Σ_j (...)``.

    Equal costs (``J_max = J_min``) give equal weights ``1 / B``.

    Args:
        costs: ``J`` (B,).
        eliteness: ``h`` > 0; larger values concentrate the weight on the best samples.

    Returns:
        (B,) non-negative weights summing to 1.
    """
    low, high = costs.min(), costs.max()
    span = float(high - low)
    if not span > 0.0:
        return torch.full_like(costs, 1.0 / costs.shape[0])
    weights = torch.exp(-eliteness * (costs - low) / span)
    return weights / weights.sum()


@dataclass(frozen=True)
class PIBB(BlackBoxUpdater):
    """PI-BB: reward-weighted averaging with the eliteness ``h`` (see the module docstring).

    Attributes:
        eliteness: ``h`` > 0 (the published library's default is 10).
        covariance: how the covariance moves (fixed, decay, adapt around the old mean).

    Raises:
        UpdaterError: ``eliteness`` not a finite number > 0.
    """

    name: ClassVar[str] = "pibb"
    eliteness: float = 10.0
    covariance: CovarianceRule = field(default_factory=CovarianceRule)

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "eliteness", check_positive("eliteness", self.eliteness, UpdaterError)
        )

    def update(
        self,
        distribution: GaussianDistribution,
        state: State,
        samples: torch.Tensor,
        costs: torch.Tensor,
        gradient: torch.Tensor | None = None,
    ) -> UpdateResult:
        """``μ' = Σ_k P_k θ_k``, then the covariance rule around the old mean."""
        samples, costs = check_batch(distribution, samples, costs)
        weights = pibb_weights(costs, self.eliteness)
        mean = weights @ samples
        moved = self.covariance.next(distribution, mean, samples, weights, distribution.mean)
        return UpdateResult(moved, {}, weights)
