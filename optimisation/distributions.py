r"""Gaussian search distributions over DMP weight vectors, in torch.

Policy search perturbs the ``P`` searched DMP weights (the flat vector of
:class:`optimisation.evaluation.WeightLayout`) with samples of

.. math::

    \theta \sim \mathcal N(\mu, \Sigma), \qquad
    \Sigma = \sigma^2 I \ \text{(isotropic)} \quad\text{or a full } P \times P \text{ matrix},

whose mean starts at the weights fitted to the demonstration and whose covariance sets how far
the exploration strays from it: ``σ`` is in the units of the weights (metres for the position
rows and radians for the orientation rows of a ``HOFFMANN2009`` DMP; see
:func:`optimisation.evaluation.forcing_sigma_scale` for the published, forcing-term units).
``B`` samples come from one call, ``θ_b = μ + L ε_b`` with ``ε_b ~ N(0, I)`` and the Cholesky
factor ``L`` of ``Σ`` (``L = σ I`` when isotropic), drawn from a caller-owned
:class:`torch.Generator` so that a learning session can store and restore the random stream.

Everything is float64 on the CPU: the updaters compare costs of nearby samples, and a session
that resumes must reproduce an uninterrupted one bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray

from optimisation.errors import DistributionError, WeightShapeError, check_non_negative

DTYPE = torch.float64
SYMMETRY_TOLERANCE = 1e-9
"""Largest accepted ``|Σ - Σᵀ|`` relative to ``max |Σ|``; the matrix is then symmetrised."""


def as_tensor(name: str, value: torch.Tensor | ArrayLike, shape: tuple[int, ...]) -> torch.Tensor:
    """A float64 CPU copy of ``value`` after checking its shape (-1: any length) and finiteness.

    Raises:
        WeightShapeError: for a wrong shape.
        DistributionError: for a non-finite entry.
    """
    tensor = torch.as_tensor(value, dtype=DTYPE).detach().clone()
    matches = tensor.ndim == len(shape) and all(
        n < 0 or n == m for n, m in zip(shape, tensor.shape, strict=True)
    )
    if not matches:
        expected = "(" + ", ".join("N" if n < 0 else str(n) for n in shape) + ")"
        raise WeightShapeError(f"{name} must have shape {expected}, got {tuple(tensor.shape)}")
    if not bool(torch.isfinite(tensor).all()):
        raise DistributionError(f"{name} must be finite")
    return tensor


class GaussianDistribution:
    """A multivariate normal ``N(μ, Σ)`` over ``P`` weights, isotropic or full.

    Args:
        mean: ``μ`` of shape (P,).
        covariance: a 0-d variance ``σ²`` (isotropic) or a symmetric positive definite (P, P)
            matrix (full).

    Raises:
        WeightShapeError: a mean that is not a vector or a covariance of the wrong shape.
        DistributionError: non-finite values, ``σ² <= 0``, or a full covariance that is not
            symmetric positive definite.
    """

    def __init__(
        self, mean: torch.Tensor | ArrayLike, covariance: torch.Tensor | ArrayLike
    ) -> None:
        self._mean = as_tensor("mean", mean, (-1,))
        size = self._mean.shape[0]
        if size < 1:
            raise WeightShapeError("mean must have at least one entry")
        cov = torch.as_tensor(covariance, dtype=DTYPE).detach().clone()
        if cov.ndim == 0:
            variance = float(cov)
            if not math.isfinite(variance) or variance <= 0.0:
                raise DistributionError(f"the variance σ² must be finite and > 0, got {variance}")
        else:
            cov = as_tensor("covariance", cov, (size, size))
            scale = float(cov.abs().max())
            if float((cov - cov.T).abs().max()) > SYMMETRY_TOLERANCE * scale:
                raise DistributionError("the covariance must be symmetric")
            cov = 0.5 * (cov + cov.T)
        self._covariance = cov

    @classmethod
    def isotropic(cls, mean: torch.Tensor | ArrayLike, sigma: float) -> GaussianDistribution:
        """``N(μ, σ² I)``.

        Raises:
            DistributionError: ``σ`` not a finite number > 0.
        """
        number = float(sigma)
        if not math.isfinite(number) or number <= 0.0:
            raise DistributionError(f"sigma must be a finite number > 0, got {sigma!r}")
        return cls(mean, torch.tensor(number**2, dtype=DTYPE))

    @property
    def mean(self) -> torch.Tensor:
        """``μ`` (P,) (a copy)."""
        return self._mean.clone()

    @property
    def covariance(self) -> torch.Tensor:
        """The stored covariance: 0-d ``σ²`` (isotropic) or (P, P) (a copy)."""
        return self._covariance.clone()

    @property
    def size(self) -> int:
        """``P``, the number of weights."""
        return int(self._mean.shape[0])

    @property
    def is_isotropic(self) -> bool:
        """Whether ``Σ = σ² I``."""
        return self._covariance.ndim == 0

    @property
    def sigma(self) -> float:
        """``σ``; for a full covariance the RMS standard deviation ``sqrt(tr Σ / P)``."""
        if self.is_isotropic:
            return math.sqrt(float(self._covariance))
        return math.sqrt(float(torch.trace(self._covariance)) / self.size)

    def full_covariance(self) -> torch.Tensor:
        """``Σ`` as a (P, P) matrix."""
        if self.is_isotropic:
            return self._covariance * torch.eye(self.size, dtype=DTYPE)
        return self._covariance.clone()

    @cached_property
    def _cholesky(self) -> torch.Tensor:
        factor, info = torch.linalg.cholesky_ex(self._covariance)
        if int(info) != 0:
            raise DistributionError(
                "the covariance is not positive definite (Cholesky failed at column "
                f"{int(info)}); bound it from below with min_sigma > 0"
            )
        return factor

    def check(self) -> GaussianDistribution:
        """``self`` after checking that samples can be drawn (a full ``Σ`` is positive definite).

        Raises:
            DistributionError: a full covariance that is not positive definite.
        """
        if not self.is_isotropic:
            _ = self._cholesky
        return self

    def sample(self, n: int, generator: torch.Generator) -> torch.Tensor:
        """``n`` samples (n, P), ``θ = μ + L ε`` with ``ε ~ N(0, I)`` drawn from ``generator``."""
        noise = torch.randn(n, self.size, generator=generator, dtype=DTYPE)
        if self.is_isotropic:
            return self._mean + math.sqrt(float(self._covariance)) * noise
        return self._mean + noise @ self._cholesky.T

    def with_mean(self, mean: torch.Tensor) -> GaussianDistribution:
        """The same covariance around another mean (P,)."""
        return GaussianDistribution(mean, self._covariance)

    def to_arrays(self) -> dict[str, NDArray[np.float64]]:
        """``{"mean": (P,), "covariance": () or (P, P)}`` as float64 numpy arrays."""
        return {"mean": self._mean.numpy().copy(), "covariance": self._covariance.numpy().copy()}

    @classmethod
    def from_arrays(cls, arrays: dict[str, NDArray[np.float64]]) -> GaussianDistribution:
        """The distribution written by :meth:`to_arrays`."""
        return cls(torch.from_numpy(arrays["mean"]), torch.from_numpy(arrays["covariance"]))


@dataclass(frozen=True)
class SigmaBounds:
    """Bounds ``[min_sigma, max_sigma]`` on the standard deviations of a distribution.

    A full covariance is bounded along its principal axes: with ``Σ = V diag(λ) Vᵀ``, the
    bounded matrix is ``V diag(clip(λ, σ_min², σ_max²)) Vᵀ``; an isotropic ``σ`` is clipped.
    Bounds stop a decaying or adapting covariance from collapsing (no exploration left) or
    exploding (unsafe rollouts).

    Attributes:
        min_sigma: smallest standard deviation (units of the weights), >= 0.
        max_sigma: largest standard deviation, >= ``min_sigma`` (``inf``: unbounded).

    Raises:
        DistributionError: negative or NaN bounds, or ``min_sigma > max_sigma``.
    """

    min_sigma: float = 0.0
    max_sigma: float = math.inf

    def __post_init__(self) -> None:
        low = check_non_negative("min_sigma", self.min_sigma, DistributionError)
        high = float(self.max_sigma)
        if math.isnan(high) or high < low or high <= 0.0:
            raise DistributionError(
                f"max_sigma must be > 0 and >= min_sigma = {low}, got {self.max_sigma!r}"
            )
        object.__setattr__(self, "min_sigma", low)
        object.__setattr__(self, "max_sigma", high)

    def apply(self, distribution: GaussianDistribution) -> GaussianDistribution:
        """``distribution`` with its standard deviations clipped to the bounds."""
        if distribution.is_isotropic:
            sigma = min(max(distribution.sigma, self.min_sigma), self.max_sigma)
            return GaussianDistribution.isotropic(distribution.mean, sigma)
        values, vectors = torch.linalg.eigh(distribution.covariance)
        if float(values[0]) >= self.min_sigma**2 and float(values[-1]) <= self.max_sigma**2:
            return distribution.check()
        clipped = values.clamp(self.min_sigma**2, self.max_sigma**2)
        covariance = (vectors * clipped) @ vectors.T
        return GaussianDistribution(distribution.mean, 0.5 * (covariance + covariance.T)).check()
