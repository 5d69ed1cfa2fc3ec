"""CMA-ES (Hansen 2016, "The CMA Evolution Strategy: A Tutorial") over ``N(μ, σ² C)``.

Weighted recombination of the best half, cumulative step-size adaptation with the evolution path
``p_σ``, and the rank-one (``p_c``) plus rank-μ update of the covariance; the update equations
are in :class:`CMAES`, the strategy parameters in :class:`CMAConstants`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import torch

from optimisation.distributions import DTYPE, GaussianDistribution, SigmaBounds
from optimisation.errors import DistributionError, UpdaterError
from optimisation.updaters.base import BlackBoxUpdater, State, UpdateResult, check_batch


@dataclass(frozen=True)
class CMAConstants:
    """Strategy parameters of CMA-ES for dimension ``n`` and population ``λ`` (Hansen 2016).

    Attributes:
        mu: parents ``μ = ⌊λ / 2⌋``.
        weights: recombination weights (μ,), ``w_i ∝ ln((λ + 1) / 2) - ln i``, summing to 1.
        mu_eff: variance-effective selection mass ``1 / Σ w_i²``.
        c_sigma: cumulation constant of the step-size path.
        d_sigma: damping of the step size.
        c_c: cumulation constant of the rank-one path.
        c_1: rank-one learning rate.
        c_mu: rank-μ learning rate.
        chi_n: ``E|N(0, I)| ≈ √n (1 - 1/(4n) + 1/(21 n²))``.
    """

    mu: int
    weights: torch.Tensor
    mu_eff: float
    c_sigma: float
    d_sigma: float
    c_c: float
    c_1: float
    c_mu: float
    chi_n: float

    @classmethod
    def default(cls, n: int, population: int) -> CMAConstants:
        """The tutorial's default constants."""
        mu = population // 2
        raw = math.log((population + 1) / 2) - torch.log(torch.arange(1, mu + 1, dtype=DTYPE))
        weights = raw / raw.sum()
        mu_eff = float(1.0 / (weights**2).sum())
        c_sigma = (mu_eff + 2.0) / (n + mu_eff + 5.0)
        d_sigma = 1.0 + 2.0 * max(0.0, math.sqrt((mu_eff - 1.0) / (n + 1.0)) - 1.0) + c_sigma
        c_c = (4.0 + mu_eff / n) / (n + 4.0 + 2.0 * mu_eff / n)
        c_1 = 2.0 / ((n + 1.3) ** 2 + mu_eff)
        c_mu = min(1.0 - c_1, 2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((n + 2.0) ** 2 + mu_eff))
        chi_n = math.sqrt(n) * (1.0 - 1.0 / (4.0 * n) + 1.0 / (21.0 * n**2))
        return cls(mu, weights, mu_eff, c_sigma, d_sigma, c_c, c_1, c_mu, chi_n)


@dataclass(frozen=True)
class CMAES(BlackBoxUpdater):
    r"""CMA-ES with weighted recombination, step-size control and rank-one + rank-μ updates.

    With ``y_i = (θ_{i:λ} - μ) / σ`` of the ``μ`` best samples and ``y_w = Σ w_i y_i``:

    .. math::

        μ' &= μ + σ y_w \\
        p_σ' &= (1 - c_σ) p_σ + \sqrt{c_σ (2 - c_σ) μ_{eff}}\; C^{-1/2} y_w \\
        σ' &= σ \exp\big(\tfrac{c_σ}{d_σ} (|p_σ'| / E|N(0, I)| - 1)\big) \\
        p_c' &= (1 - c_c) p_c + h_σ \sqrt{c_c (2 - c_c) μ_{eff}}\; y_w \\
        C' &= (1 + c_1 δ(h_σ) - c_1 - c_μ) C + c_1 p_c' p_c'^T + c_μ Σ_i w_i y_i y_i^T

    with the stall indicator ``h_σ = [|p_σ'| / √(1 - (1 - c_σ)^{2(g+1)}) < (1.4 + 2/(n+1))
    E|N(0, I)|]`` and ``δ(h_σ) = (1 - h_σ) c_c (2 - c_c)``. ``C^{-1/2}`` comes from an
    eigendecomposition of ``C`` at every update. The population ``λ`` is the number of samples
    per update (at least 2). The distribution handed to :meth:`update` must be the one the
    previous update returned: the state carries ``σ`` and ``C`` of ``Σ = σ² C``.

    Attributes:
        min_sigma: lower bound on the step size ``σ`` (0: none).
        max_sigma: upper bound on ``σ``.

    Raises:
        UpdaterError: invalid bounds.
    """

    name: ClassVar[str] = "cmaes"
    min_sigma: float = 0.0
    max_sigma: float = math.inf

    def __post_init__(self) -> None:
        try:
            SigmaBounds(self.min_sigma, self.max_sigma)
        except DistributionError as exc:
            raise UpdaterError(str(exc)) from exc

    def initial_state(self, distribution: GaussianDistribution) -> State:
        """``σ`` = the distribution's (RMS) σ, ``C = Σ / σ²``, zero paths, generation 0."""
        sigma = distribution.sigma
        n = distribution.size
        return {
            "sigma": torch.tensor(sigma, dtype=DTYPE),
            "C": distribution.full_covariance() / sigma**2,
            "p_sigma": torch.zeros(n, dtype=DTYPE),
            "p_c": torch.zeros(n, dtype=DTYPE),
            "generation": torch.tensor(0.0, dtype=DTYPE),
        }

    def update(
        self,
        distribution: GaussianDistribution,
        state: State,
        samples: torch.Tensor,
        costs: torch.Tensor,
        gradient: torch.Tensor | None = None,
    ) -> UpdateResult:
        """One generation (see the class docstring)."""
        samples, costs = check_batch(distribution, samples, costs)
        population, n = samples.shape
        if population < 2:
            raise UpdaterError(f"CMA-ES needs at least 2 samples per update, got {population}")
        k = CMAConstants.default(n, population)
        sigma = float(state["sigma"])
        cov, p_sigma, p_c = state["C"], state["p_sigma"], state["p_c"]
        generation = float(state["generation"])
        mean = distribution.mean
        order = torch.argsort(costs, stable=True)[: k.mu]
        steps = (samples[order] - mean) / sigma
        step = k.weights @ steps
        new_mean = mean + sigma * step

        values, vectors = torch.linalg.eigh(cov)
        whitened = vectors @ ((vectors.T @ step) / values.clamp_min(1e-300).sqrt())
        p_sigma = (1.0 - k.c_sigma) * p_sigma + math.sqrt(
            k.c_sigma * (2.0 - k.c_sigma) * k.mu_eff
        ) * whitened
        path_norm = float(torch.linalg.vector_norm(p_sigma))
        new_sigma = sigma * math.exp((k.c_sigma / k.d_sigma) * (path_norm / k.chi_n - 1.0))
        new_sigma = min(max(new_sigma, self.min_sigma), self.max_sigma)
        correction = math.sqrt(1.0 - (1.0 - k.c_sigma) ** (2.0 * (generation + 1.0)))
        h_sigma = 1.0 if path_norm / correction < (1.4 + 2.0 / (n + 1.0)) * k.chi_n else 0.0
        p_c = (1.0 - k.c_c) * p_c + h_sigma * math.sqrt(k.c_c * (2.0 - k.c_c) * k.mu_eff) * step
        delta = (1.0 - h_sigma) * k.c_c * (2.0 - k.c_c)
        rank_mu = (steps * k.weights[:, None]).T @ steps
        cov = (
            (1.0 + k.c_1 * delta - k.c_1 - k.c_mu) * cov
            + k.c_1 * torch.outer(p_c, p_c)
            + k.c_mu * rank_mu
        )
        cov = 0.5 * (cov + cov.T)
        weights = torch.zeros_like(costs)
        weights[order] = k.weights
        next_state = {
            "sigma": torch.tensor(new_sigma, dtype=DTYPE),
            "C": cov,
            "p_sigma": p_sigma,
            "p_c": p_c,
            "generation": torch.tensor(generation + 1.0, dtype=DTYPE),
        }
        return UpdateResult(GaussianDistribution(new_mean, new_sigma**2 * cov), next_state, weights)
