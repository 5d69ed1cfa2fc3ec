r"""Updaters of a Gaussian search distribution from costed samples: PI-BB, CEM, CMA-ES, PoWER.

One update takes the distribution ``N(μ, Σ)`` the samples came from, the samples ``θ_k``
(B, P) and their total costs ``J_k`` (B,), and returns the next distribution and the updater's
state (a dict of float64 tensors that a learning session stores with every update, so that a
resumed run continues exactly). All of them only rank or rescale costs, so a cost's units and
offset do not matter.

- **PI-BB** (Stulp and Sigaud 2012, "Policy improvement methods: between black-box optimization
  and episodic reinforcement learning"; the updater of the published system's DMP library):
  reward-weighted averaging with the eliteness ``h``,

  .. math::

      P_k = \frac{\exp(-h (J_k - J_{\min}) / (J_{\max} - J_{\min}))}
                 {\sum_j \exp(-h (J_j - J_{\min}) / (J_{\max} - J_{\min}))},
      \qquad \mu' = \sum_k P_k \theta_k .

- **CEM** (Rubinstein's cross-entropy method): the mean and covariance of the
  ``round(ρ B)`` lowest-cost samples (the elites), each weighted equally.
- **CMA-ES** (Hansen 2016, "The CMA Evolution Strategy: A Tutorial"): weighted recombination of
  the best half, cumulative step-size adaptation with the evolution path ``p_σ``, and the rank-one
  (``p_c``) plus rank-μ update of the covariance, ``N(μ, σ² C)``.
- **PoWER** (Kober and Peters 2009, "Policy search for motor primitives in robotics"): the mean
  moves by the reward-weighted average of the explorations ``θ_k - μ`` of the ``n_best`` best
  samples seen so far (importance sampling over this and earlier updates), with the reward
  ``R_k = exp(-h Ĵ_k)`` of the costs normalised to [0, 1] over that pool.

PI-BB, CEM and PoWER move the covariance by a :class:`CovarianceRule`: fixed, decay or
adaptation (the reward-weighted sample covariance, PI²-CMA style), within ``[min_sigma,
max_sigma]``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, ClassVar, Protocol, cast

import torch

from optimisation.distributions import DTYPE, GaussianDistribution, SigmaBounds
from optimisation.errors import (
    DistributionError,
    UpdaterError,
    WeightShapeError,
    check_count,
    check_positive,
)

State = dict[str, torch.Tensor]
"""An updater's state: named float64 tensors (empty for memoryless updaters)."""

COVARIANCE_MODES = ("fixed", "decay", "adapt")


@dataclass(frozen=True)
class UpdateResult:
    """The outcome of one update.

    Attributes:
        distribution: the next search distribution.
        state: the updater's next state.
        weights: (B,) the weight each of this update's samples got in the new mean (0 for
            samples that were not used).
    """

    distribution: GaussianDistribution
    state: State
    weights: torch.Tensor


class Updater(Protocol):
    """What a learning session needs of an updater."""

    name: ClassVar[str]
    differentiable: ClassVar[bool]
    """True when :meth:`update` needs the cost gradient (see :mod:`optimisation.gradient`)."""

    def parameters(self) -> dict[str, Any]:
        """The hyperparameters, as plain data (stored with a session, compared on resume)."""
        ...

    def initial_state(self, distribution: GaussianDistribution) -> State:
        """The state before the first update from ``distribution``."""
        ...

    def propose(
        self, distribution: GaussianDistribution, state: State, n: int, generator: torch.Generator
    ) -> torch.Tensor:
        """The weight vectors (n, P) to evaluate in this update."""
        ...

    def update(
        self,
        distribution: GaussianDistribution,
        state: State,
        samples: torch.Tensor,
        costs: torch.Tensor,
        gradient: torch.Tensor | None = None,
    ) -> UpdateResult:
        """The next distribution from the evaluated ``samples`` (B, P) and ``costs`` (B,)."""
        ...


def check_batch(
    distribution: GaussianDistribution, samples: torch.Tensor, costs: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """``samples`` (B, P) and ``costs`` (B,) as float64, checked against ``distribution``.

    Raises:
        WeightShapeError: shapes that do not agree with each other or with ``P``.
        UpdaterError: a non-finite cost.
    """
    samples = torch.as_tensor(samples, dtype=DTYPE).detach()
    costs = torch.as_tensor(costs, dtype=DTYPE).detach()
    if samples.ndim != 2 or samples.shape[1] != distribution.size or samples.shape[0] < 1:
        raise WeightShapeError(
            f"samples must have shape (B, {distribution.size}) with B >= 1, "
            f"got {tuple(samples.shape)}"
        )
    if costs.shape != (samples.shape[0],):
        raise WeightShapeError(
            f"costs must have shape ({samples.shape[0]},), one per sample, got {tuple(costs.shape)}"
        )
    if not bool(torch.isfinite(costs).all()):
        raise UpdaterError(f"costs must be finite, got {costs.tolist()}")
    return samples, costs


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


class BlackBoxUpdater:
    """Shared by the sampling updaters: samples come from the distribution itself."""

    name: ClassVar[str]
    differentiable: ClassVar[bool] = False

    def parameters(self) -> dict[str, Any]:
        """The hyperparameters as plain data."""
        return asdict(cast(Any, self))

    def initial_state(self, distribution: GaussianDistribution) -> State:
        """No state."""
        return {}

    def propose(
        self, distribution: GaussianDistribution, state: State, n: int, generator: torch.Generator
    ) -> torch.Tensor:
        """``n`` samples of ``distribution``."""
        return distribution.sample(check_count("samples per update", n, UpdaterError), generator)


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
