"""What every updater of a search distribution shares: its state, its result, its protocol.

An update takes the distribution ``N(μ, Σ)`` the samples came from, the samples ``θ_k`` (B, P)
and their total costs ``J_k`` (B,), and returns an :class:`UpdateResult`: the next distribution
and the updater's :data:`State`. :class:`BlackBoxUpdater` is the base of the sampling updaters
(PI-BB, CEM, CMA-ES, PoWER), whose samples come from the distribution itself.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, ClassVar, Protocol, cast

import torch

from optimisation.distributions import DTYPE, GaussianDistribution
from optimisation.errors import UpdaterError, WeightShapeError, check_count

State = dict[str, torch.Tensor]
"""An updater's state: named float64 tensors (empty for memoryless updaters)."""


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
