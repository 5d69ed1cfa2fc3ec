"""How PI-BB, CEM and PoWER move the covariance after the mean: fixed, decay or adaptation.

Adaptation is the reward-weighted sample covariance (PI²-CMA style); decay and adaptation bound
the standard deviations to ``[min_sigma, max_sigma]`` (units of the weights).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from optimisation.distributions import GaussianDistribution, SigmaBounds
from optimisation.errors import DistributionError, UpdaterError, check_positive

COVARIANCE_MODES = ("fixed", "decay", "adapt")


def weighted_covariance(
    samples: torch.Tensor, weights: torch.Tensor, centre: torch.Tensor
) -> torch.Tensor:
    """``Σ_k w_k (θ_k - c)(θ_k - c)ᵀ`` (P, P) of samples (B, P) around ``centre`` (P,)."""
    deviations = samples - centre
    return (deviations * weights[:, None]).T @ deviations


@dataclass(frozen=True)
class CovarianceRule:
    r"""How PI-BB, CEM and PoWER move the covariance after the mean.

    - ``fixed``: ``Σ' = Σ``.
    - ``decay``: ``Σ' = γ² Σ`` (every standard deviation shrinks by the factor ``γ``).
    - ``adapt``: ``Σ' = (1 - η) Σ + η Σ_w`` with the weighted sample covariance
      ``Σ_w = Σ_k w_k (θ_k - c)(θ_k - c)ᵀ`` around ``c`` (the old mean for PI-BB and PoWER,
      the new one for CEM); an isotropic distribution stays isotropic,
      ``σ'² = (1 - η) σ² + η tr(Σ_w) / P``.

    ``decay`` and ``adapt`` then bound the standard deviations to ``[min_sigma, max_sigma]``
    (:class:`~optimisation.distributions.SigmaBounds`).

    Attributes:
        mode: ``"fixed"``, ``"decay"`` or ``"adapt"``.
        decay: ``γ`` in (0, 1].
        learning_rate: ``η`` in (0, 1].
        min_sigma: lower bound (units of the weights); ``adapt`` needs it > 0, since fewer
            samples than weights give a singular ``Σ_w``.
        max_sigma: upper bound.

    Raises:
        UpdaterError: an unknown mode or a value out of range.
    """

    mode: str = "fixed"
    decay: float = 0.95
    learning_rate: float = 1.0
    min_sigma: float = 0.0
    max_sigma: float = math.inf

    def __post_init__(self) -> None:
        if self.mode not in COVARIANCE_MODES:
            raise UpdaterError(
                f"covariance mode must be one of {', '.join(COVARIANCE_MODES)}, got {self.mode!r}"
            )
        for name in ("decay", "learning_rate"):
            value = check_positive(name, getattr(self, name), UpdaterError)
            if value > 1.0:
                raise UpdaterError(f"{name} must lie in (0, 1], got {value}")
            object.__setattr__(self, name, value)
        try:
            bounds = SigmaBounds(self.min_sigma, self.max_sigma)
        except DistributionError as exc:
            raise UpdaterError(str(exc)) from exc
        if self.mode == "adapt" and bounds.min_sigma <= 0.0:
            raise UpdaterError(
                "covariance adaptation needs min_sigma > 0: with fewer samples than weights the "
                "weighted sample covariance is singular"
            )
        object.__setattr__(self, "min_sigma", bounds.min_sigma)
        object.__setattr__(self, "max_sigma", bounds.max_sigma)

    def next(
        self,
        distribution: GaussianDistribution,
        mean: torch.Tensor,
        samples: torch.Tensor,
        weights: torch.Tensor,
        centre: torch.Tensor,
    ) -> GaussianDistribution:
        """The distribution around ``mean`` with the covariance moved by this rule.

        Args:
            distribution: the distribution the samples came from.
            mean: the new mean (P,).
            samples: (B, P).
            weights: (B,) summing to 1.
            centre: ``c`` (P,) of the weighted sample covariance.
        """
        if self.mode == "fixed":
            return distribution.with_mean(mean)
        if self.mode == "decay":
            moved = GaussianDistribution(mean, self.decay**2 * distribution.covariance)
        else:
            sample_cov = weighted_covariance(samples, weights, centre)
            eta = self.learning_rate
            if distribution.is_isotropic:
                target = torch.trace(sample_cov) / distribution.size
                covariance = (1.0 - eta) * distribution.covariance + eta * target
                sigma = math.sqrt(max(float(covariance), self.min_sigma**2))
                moved = GaussianDistribution.isotropic(mean, sigma)
            else:
                covariance = (1.0 - eta) * distribution.covariance + eta * sample_cov
                moved = GaussianDistribution(mean, 0.5 * (covariance + covariance.T))
        return SigmaBounds(self.min_sigma, self.max_sigma).apply(moved)
