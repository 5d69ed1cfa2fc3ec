r"""Gradient-based refinement of the weights through the differentiable DMP: Adam.

For a differentiable cost (every kinematic term of :mod:`optimisation.costs` except the
joint-limit margin) of a differentiable rollout (:mod:`optimisation.evaluation`), the gradient
``g = ∇_θ J(θ)`` of the total cost at the mean comes from autograd through the batched DMP
integrator, and Adam (Kingma and Ba 2015) moves the mean:

.. math::

    m_t = β_1 m_{t-1} + (1 - β_1) g, \qquad v_t = β_2 v_{t-1} + (1 - β_2) g^2, \qquad
    μ_t = μ_{t-1} - α \frac{m_t / (1 - β_1^t)}{\sqrt{v_t / (1 - β_2^t)} + ε} .

:class:`Adam` has the updater interface (:class:`optimisation.updaters.Updater`) with
``differentiable = True``: it proposes the mean alone, the session evaluates it with gradients,
and the moments ``m``, ``v`` and the step count are the state stored with each update, so a
resumed refinement continues exactly. The covariance of the distribution is carried along
unchanged (no exploration).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, ClassVar

import torch

from optimisation.distributions import DTYPE, GaussianDistribution
from optimisation.errors import UpdaterError, WeightShapeError, check_positive
from optimisation.updaters.base import State, UpdateResult, check_batch


@dataclass(frozen=True)
class Adam:
    """Adam on the mean weights (see the module docstring).

    Attributes:
        learning_rate: ``α`` > 0 (units of the weights per step).
        beta1: ``β_1`` in [0, 1).
        beta2: ``β_2`` in [0, 1).
        epsilon: ``ε`` > 0.

    Raises:
        UpdaterError: a value out of range.
    """

    name: ClassVar[str] = "adam"
    differentiable: ClassVar[bool] = True
    learning_rate: float = 0.01
    beta1: float = 0.9
    beta2: float = 0.999
    epsilon: float = 1e-8

    def __post_init__(self) -> None:
        for name in ("learning_rate", "epsilon"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name), UpdaterError))
        for name in ("beta1", "beta2"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and 0.0 <= value < 1.0):
                raise UpdaterError(f"{name} must lie in [0, 1), got {value!r}")

    def parameters(self) -> dict[str, Any]:
        """The hyperparameters as plain data."""
        return asdict(self)

    def initial_state(self, distribution: GaussianDistribution) -> State:
        """Zero moments, step 0."""
        zeros = torch.zeros(distribution.size, dtype=DTYPE)
        return {"m": zeros, "v": zeros.clone(), "step": torch.tensor(0.0, dtype=DTYPE)}

    def propose(
        self, distribution: GaussianDistribution, state: State, n: int, generator: torch.Generator
    ) -> torch.Tensor:
        """The mean alone, (1, P): the gradient is taken there (``n`` is ignored)."""
        return distribution.mean[None]

    def update(
        self,
        distribution: GaussianDistribution,
        state: State,
        samples: torch.Tensor,
        costs: torch.Tensor,
        gradient: torch.Tensor | None = None,
    ) -> UpdateResult:
        """One Adam step of the mean with the cost gradient (1, P) at the proposed mean.

        Raises:
            UpdaterError: no gradient given.
            WeightShapeError: a gradient of the wrong shape.
        """
        samples, costs = check_batch(distribution, samples, costs)
        if gradient is None:
            raise UpdaterError("Adam needs the gradient of the cost at the mean")
        grad = torch.as_tensor(gradient, dtype=DTYPE).detach()
        if grad.shape != samples.shape:
            raise WeightShapeError(
                f"gradient must have the samples' shape {tuple(samples.shape)}, "
                f"got {tuple(grad.shape)}"
            )
        if not bool(torch.isfinite(grad).all()):
            raise UpdaterError("the cost gradient is not finite")
        g = grad[0]
        step = float(state["step"]) + 1.0
        m = self.beta1 * state["m"] + (1.0 - self.beta1) * g
        v = self.beta2 * state["v"] + (1.0 - self.beta2) * g * g
        m_hat = m / (1.0 - self.beta1**step)
        v_hat = v / (1.0 - self.beta2**step)
        mean = distribution.mean - self.learning_rate * m_hat / (v_hat.sqrt() + self.epsilon)
        weights = torch.ones(1, dtype=DTYPE)
        next_state = {"m": m, "v": v, "step": torch.tensor(step, dtype=DTYPE)}
        return UpdateResult(distribution.with_mean(mean), next_state, weights)
