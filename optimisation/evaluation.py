r"""Kinematic evaluation: weight vectors -> batched DMP rollouts -> costs, in one pass.

The searched parameters ``θ`` (B, P) are rows of a DMP's forcing-term weights
(:class:`WeightLayout`); a rollout maps them to a :class:`~optimisation.costs.Trajectory` and
a :class:`~optimisation.costs.CompositeCost` maps that to cost components. Two rollouts:

- :class:`CartesianRollout`: a :class:`skills.dmp.CartesianDMP` through the batched,
  differentiable integrator :func:`skills.dmp.batch.batch_rollout` (positions and attitudes).
- :class:`PositionRollout`: a ``d``-dimensional position DMP (the 1-D and 2-D tasks of the
  policy-search literature) built from the transformation system of :mod:`skills.dmp.position`.
  That system is linear and time-invariant, so its open-loop rollout from rest is an exact
  affine map of the weights,

  .. math::

      y_d(t_k) = g_d - z_d(t_k) - s_d \sum_i U_{k i} w_{d i},

  with the free response ``z_d`` (the start error ``e_{0,d} = g_d - y_{0,d}`` and the forcing
  offset ``-o_d x``) and the unit responses ``U_{k i}`` to each basis function, both integrated
  once by :func:`skills.dmp.position.integrate` (the integrator :meth:`CartesianDMP.rollout`
  uses, so the two agree to rounding). A batch is then one matrix product: differentiable and
  about a microsecond per rollout.

:class:`KinematicEvaluator` ties a rollout and a cost together (the ``kinematic`` mode); the
``physical`` mode is :class:`optimisation.physical.PhysicalEvaluator`. Both follow
:class:`Evaluator`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import torch
from numpy.typing import ArrayLike

from optimisation.costs import CompositeCost, CostBreakdown, Deviation, Trajectory
from optimisation.distributions import DTYPE
from optimisation.errors import DistributionError, WeightShapeError
from skills.dmp import CanonicalSystem, CartesianDMP, Formulation, Gains, PhaseBasis
from skills.dmp.batch import batch_rollout
from skills.dmp.canonical import DEFAULT_ALPHA_X, DEFAULT_OVERLAP, check_positive
from skills.dmp.position import forcing_offset, forcing_scale, integrate

DIMENSION_NAMES = ("x", "y", "z", "rx", "ry", "rz")
"""Rows of a Cartesian DMP's weights: position (m) then rotation vector (rad)."""


def forcing_sigma_scale(dmp: CartesianDMP) -> float:
    r"""Factor from an exploration ``σ`` in forcing-term units to one in weight units.

    The published system (its DMP library, dmpbbo) perturbs the weights of the forcing term
    ``f`` of ``τ ż = K (g - y) - D z + f``, in the units of ``K (g - y)``. Our ``HOFFMANN2009``
    weights are that forcing divided by the stiffness, ``f = K w - K (g - y₀) x`` (see
    :class:`skills.dmp.Formulation`), so ``σ_w = σ_f / K``: the published ``σ = 1`` is
    ``1 / 156.25 = 6.4 mm`` per weight with the default gains, ``σ = 20`` is 12.8 cm.

    Raises:
        DistributionError: for ``IJSPEERT2013``, whose weights are relative to each dimension's
            displacement (give ``σ`` in weight units there).
    """
    if dmp.formulation is not Formulation.HOFFMANN2009:
        raise DistributionError(
            f"forcing-term units are defined for formulation 'hoffmann2009', the DMP uses "
            f"{dmp.formulation.value!r}; give sigma in weight units"
        )
    return 1.0 / dmp.gains.stiffness


class WeightLayout:
    """Which rows of a Cartesian DMP's (6, n_basis) weights are searched, as a flat vector.

    ``θ`` stacks the searched rows in the order x, y, z, rx, ry, rz (row-major, like
    :meth:`CartesianDMP.weights` ``.ravel()``); the other rows stay at ``base``.

    Args:
        base: the DMP's weights (6, n_basis): the fixed rows and the initial searched ones.
        dims: names of the searched rows (a subset of :data:`DIMENSION_NAMES`).

    Raises:
        WeightShapeError: a base of the wrong shape, or unknown or repeated dimension names.
    """

    def __init__(self, base: ArrayLike, dims: Sequence[str] = DIMENSION_NAMES) -> None:
        weights = np.asarray(base, dtype=float)
        if weights.ndim != 2 or weights.shape[0] != len(DIMENSION_NAMES):
            raise WeightShapeError(
                f"base weights must have shape (6, n_basis), got {weights.shape}"
            )
        unknown = [d for d in dims if d not in DIMENSION_NAMES]
        if unknown or len(set(dims)) != len(dims) or not dims:
            raise WeightShapeError(
                f"dims must be distinct names among {', '.join(DIMENSION_NAMES)}, got {list(dims)}"
            )
        self.rows = tuple(sorted(DIMENSION_NAMES.index(d) for d in dims))
        self.dims = tuple(DIMENSION_NAMES[r] for r in self.rows)
        self.n_basis = int(weights.shape[1])
        self._base = torch.as_tensor(weights, dtype=DTYPE)
        self._index = torch.tensor(self.rows)

    @property
    def size(self) -> int:
        """``P = len(dims) × n_basis``."""
        return len(self.rows) * self.n_basis

    def initial(self) -> torch.Tensor:
        """The searched rows of the base weights, flat (P,)."""
        return self._base[self._index].reshape(-1).clone()

    def check(self, theta: torch.Tensor) -> torch.Tensor:
        """``theta`` as a float64 (B, P) tensor (autograd history kept).

        Raises:
            WeightShapeError: a wrong shape.
        """
        theta = torch.as_tensor(theta, dtype=DTYPE)
        if theta.ndim != 2 or theta.shape[1] != self.size:
            raise WeightShapeError(
                f"weights must have shape (B, {self.size}) ({len(self.rows)} rows "
                f"{'/'.join(self.dims)} x {self.n_basis} basis functions), got {tuple(theta.shape)}"
            )
        return theta

    def expand(self, theta: torch.Tensor) -> torch.Tensor:
        """Full DMP weights (B, 6, n_basis) from ``θ`` (B, P), differentiable."""
        theta = self.check(theta)
        batch = theta.shape[0]
        rows = theta.reshape(batch, len(self.rows), self.n_basis)
        return self._base.expand(batch, -1, -1).index_copy(1, self._index, rows)

    def weights(self, theta: torch.Tensor) -> np.ndarray:
        """Full DMP weights (6, n_basis) of one flat vector ``θ`` (P,), as numpy."""
        return self.expand(torch.as_tensor(theta, dtype=DTYPE)[None])[0].detach().numpy()


class Rollout(Protocol):
    """Weight vectors (B, P) -> rollouts."""

    @property
    def size(self) -> int:
        """``P``."""
        ...

    def __call__(self, theta: torch.Tensor) -> Trajectory:
        """The rollouts of ``theta`` (B, P)."""
        ...


class CartesianRollout:
    """Open-loop rollouts of a Cartesian DMP for searched weight rows (batched, differentiable).

    Args:
        dmp: the DMP (gains, basis, start, goal, ``τ``); its weights are the layout's base.
        layout: the searched rows.
        dt: sampling step (s).
        start_position: (3,) m; None: the demonstrated start.
        goal_position: (3,) m; None: the demonstrated goal.
        duration: integration time (s); None: ``τ``.

    Raises:
        WeightShapeError: a layout with another number of basis functions than the DMP.
        DMPError: a ``dt`` that is not > 0.
    """

    def __init__(
        self,
        dmp: CartesianDMP,
        layout: WeightLayout,
        dt: float,
        *,
        start_position: ArrayLike | None = None,
        goal_position: ArrayLike | None = None,
        duration: float | None = None,
    ) -> None:
        if layout.n_basis != dmp.n_basis:
            raise WeightShapeError(
                f"the layout has {layout.n_basis} basis functions, the DMP {dmp.n_basis}"
            )
        self.dmp = dmp
        self.layout = layout
        self.dt = check_positive("dt", dt, "s")
        self.start_position = start_position
        self.goal_position = goal_position
        self.duration = duration

    @property
    def size(self) -> int:
        """``P``."""
        return self.layout.size

    def __call__(self, theta: torch.Tensor) -> Trajectory:
        """Positions (B, T, 3) and attitudes (B, T, 4) of the rollouts of ``θ`` (B, P)."""
        _, positions, quaternions = batch_rollout(
            self.dmp,
            self.layout.expand(theta),
            self.dt,
            start_position=self.start_position,
            goal_position=self.goal_position,
            duration=self.duration,
            dtype=DTYPE,
        )
        return Trajectory(self.dt, positions, quaternions)


class PositionRollout:
    """Rollouts of a ``d``-dimensional position DMP as an exact affine map of its weights.

    ``θ`` is the (d, n_basis) weight matrix flattened row-major. See the module docstring.

    Args:
        start: ``y₀`` (d,), m.
        goal: ``g`` (d,), m.
        tau: temporal scaling ``τ`` (s).
        dt: integration and sampling step (s).
        n_basis: basis functions per dimension.
        duration: integration time (s); None: ``τ``.
        gains: transformation-system gains.
        alpha_x: decay of the canonical system.
        overlap: basis-function overlap.
        formulation: how the forcing term enters.

    Raises:
        DMPError: invalid DMP parameters or a step, ``τ`` or duration that is not > 0 (from
            :mod:`skills.dmp`).
        WeightShapeError: start and goal of different sizes.
    """

    def __init__(
        self,
        start: ArrayLike,
        goal: ArrayLike,
        tau: float,
        dt: float,
        n_basis: int,
        *,
        duration: float | None = None,
        gains: Gains | None = None,
        alpha_x: float = DEFAULT_ALPHA_X,
        overlap: float = DEFAULT_OVERLAP,
        formulation: Formulation = Formulation.HOFFMANN2009,
    ) -> None:
        start_array = np.atleast_1d(np.asarray(start, dtype=float))
        goal_array = np.atleast_1d(np.asarray(goal, dtype=float))
        if start_array.ndim != 1 or start_array.shape != goal_array.shape:
            raise WeightShapeError(
                f"start and goal must be vectors of one size, got {start_array.shape} and "
                f"{goal_array.shape}"
            )
        gains = gains or Gains()
        canonical = CanonicalSystem(alpha_x)
        basis = PhaseBasis(n_basis, canonical.alpha_x, overlap)
        self.dims = len(start_array)
        self.n_basis = basis.n_basis
        self.dt = check_positive("dt", dt, "s")
        tau = check_positive("tau", tau, "s")
        duration = tau if duration is None else check_positive("duration", duration, "s")
        n_steps = max(1, round(duration / self.dt))
        phase = canonical.phase(self.dt * np.arange(n_steps), tau)
        start_error = goal_array - start_array
        scale = forcing_scale(formulation, gains, start_error)
        offset = forcing_offset(formulation, gains, start_error)
        free = integrate(gains, tau, self.dt, start_error, -offset * phase[:, None])
        unit = integrate(gains, tau, self.dt, np.zeros(self.n_basis), basis(phase))
        self._affine = torch.as_tensor(goal_array - free, dtype=DTYPE)
        self._unit = torch.as_tensor(unit.T, dtype=DTYPE)
        self._scale = torch.as_tensor(scale, dtype=DTYPE)

    @classmethod
    def fit(
        cls, t: ArrayLike, positions: ArrayLike, n_basis: int, dt: float, **kwargs: float
    ) -> tuple[PositionRollout, torch.Tensor]:
        """Fit a position DMP to a demonstration with :meth:`CartesianDMP.fit`.

        The ``d`` <= 3 columns are the first position rows of a Cartesian DMP (the rest held
        at 0, the attitude constant), so the fit is the skill library's own.

        Args:
            t: sample times (N,), s.
            positions: (N, d) positions, m.
            n_basis: basis functions per dimension.
            dt: the rollout's step (s).
            **kwargs: gains of :meth:`CartesianDMP.fit` (``alpha``, ``beta``, ``alpha_x``,
                ``basis_overlap``).

        Returns:
            The rollout from the demonstration's start to its goal and the fitted weights
            (d n_basis,).
        """
        samples = np.asarray(positions, dtype=float)
        if samples.ndim != 2 or not 1 <= samples.shape[1] <= 3:
            raise WeightShapeError(f"positions must have shape (N, 1..3), got {samples.shape}")
        dims = samples.shape[1]
        padded = np.zeros((len(samples), 3))
        padded[:, :dims] = samples
        attitude = np.tile([1.0, 0.0, 0.0, 0.0], (len(samples), 1))
        dmp = CartesianDMP.fit(t, padded, attitude, n_basis, **kwargs)
        rollout = cls(
            dmp.start_position[:dims],
            dmp.goal_position[:dims],
            dmp.tau,
            dt,
            n_basis,
            gains=dmp.gains,
            alpha_x=dmp.alpha_x,
            overlap=dmp.basis_overlap,
        )
        return rollout, torch.as_tensor(dmp.weights[:dims].ravel(), dtype=DTYPE)

    @property
    def size(self) -> int:
        """``P = d × n_basis``."""
        return self.dims * self.n_basis

    def __call__(self, theta: torch.Tensor) -> Trajectory:
        """Positions (B, T, d) of the rollouts of ``θ`` (B, P)."""
        theta = torch.as_tensor(theta, dtype=DTYPE)
        if theta.ndim != 2 or theta.shape[1] != self.size:
            raise WeightShapeError(
                f"weights must have shape (B, {self.size}) ({self.dims} x {self.n_basis}), "
                f"got {tuple(theta.shape)}"
            )
        weights = theta.reshape(-1, self.dims, self.n_basis) * self._scale[:, None]
        return Trajectory(self.dt, self._affine - (weights @ self._unit).transpose(1, 2))


@dataclass(frozen=True)
class Evaluation:
    """Costs and diagnostics of a batch of weight vectors.

    Attributes:
        costs: the weighted cost components (B,) each.
        metrics: further per-rollout figures that are not costs (B,) each, e.g.
            ``max_deviation`` (m) or ``success`` (0/1).
    """

    costs: CostBreakdown
    metrics: Mapping[str, torch.Tensor] = field(default_factory=dict)


class Evaluator(Protocol):
    """What a learning session needs to score samples (kinematic or physical mode)."""

    @property
    def size(self) -> int:
        """``P``, the length of a weight vector."""
        ...

    def __call__(self, samples: torch.Tensor, seeds: Sequence[int]) -> Evaluation:
        """Score ``samples`` (B, P); ``seeds`` (B,) seed each rollout's episode where it has one."""
        ...


class KinematicEvaluator:
    """The kinematic mode: costs of batched DMP rollouts (deterministic; seeds are unused).

    Args:
        rollout: weight vectors -> rollouts.
        cost: the weighted cost.
        deviation: if given, its largest distance per rollout is reported as the metric
            ``max_deviation`` (m).
    """

    def __init__(
        self, rollout: Rollout, cost: CompositeCost, deviation: Deviation | None = None
    ) -> None:
        self.rollout = rollout
        self.cost = cost
        self.deviation = deviation

    @property
    def size(self) -> int:
        """``P``."""
        return self.rollout.size

    def __call__(self, samples: torch.Tensor, seeds: Sequence[int]) -> Evaluation:
        """Costs (and ``max_deviation``) of ``samples`` (B, P); differentiable."""
        trajectory = self.rollout(samples)
        metrics = {}
        if self.deviation is not None:
            metrics["max_deviation"] = self.deviation.distances(trajectory).detach().amax(dim=1)
        return Evaluation(self.cost(trajectory), metrics)
