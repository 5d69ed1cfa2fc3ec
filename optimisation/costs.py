r"""Composable, weighted cost terms of a batch of rollouts.

A rollout is a :class:`Trajectory`: ``B`` position paths (B, T, d) sampled every ``dt`` seconds
from ``t = 0`` (and optionally the attitudes (B, T, 4), w-x-y-z). Each term maps it to one value
per rollout (B,), in SI units; :class:`CompositeCost` multiplies each by its weight and reports
every weighted component separately, the total being their sum:

.. math::

    J = \sum_c w_c J_c .

Terms (derivatives by finite differences of the samples, ``Δ`` the forward difference):

- :class:`Acceleration` (the published system's cost): ``mean_t |Δ²y_t / dt²|²`` (m²/s⁴).
- :class:`Jerk`: ``mean_t |Δ³y_t / dt³|²`` (m²/s⁶).
- :class:`Deviation` from a reference (the demonstration): the mean squared distance (m²) of the
  samples from the reference *path* (the polyline through its samples, so a rollout that runs
  along the demonstration at another pace does not pay) or, with ``metric="time"``, from the
  reference sample at the same time.
- :class:`GoalError`: ``|y_T - g|²`` (m²) at the last sample.
- :class:`ViaPoint`: ``max(0, |y(t_v) - v| - r)`` (m) at the sample nearest ``t_v``.
- :class:`WorkspaceBounds`: the mean squared distance (m²) of the samples outside a box.
- :class:`JointLimitMargin`: IK of a subsampled TCP path with Pinocchio and the squared
  shortfall of the normalised joint-limit margin (dimensionless). It is *not* differentiable and
  it is slow: a damped least-squares solve (warm-started along the path) per point, about
  0.2–1 ms each, so ``points × B`` solves per evaluation (10 points × 10 rollouts: 20–100 ms).

All terms but the last are differentiable torch expressions of the positions, so the gradient
refinement (:mod:`optimisation.gradient`) can use them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import pinocchio as pin
import torch
from numpy.typing import ArrayLike

from optimisation.distributions import DTYPE
from optimisation.errors import CostError, check_count, check_non_negative, check_positive
from skills.planning.ik import IKSettings, IKSolver

MAX_REFERENCE_POINTS = 200
"""A reference path is thinned (evenly, keeping both ends) to at most this many samples."""

CHUNK_ELEMENTS = 4_000_000
"""Largest (points × segments × d) block of the path-distance computation (32 MB in float64)."""


@dataclass(frozen=True)
class Trajectory:
    """A batch of sampled rollouts.

    Attributes:
        dt: sampling step (s).
        positions: (B, T, d) positions (m), d = 1, 2 or 3.
        quaternions: (B, T, 4) unit attitudes (w, x, y, z), or None.
    """

    dt: float
    positions: torch.Tensor
    quaternions: torch.Tensor | None = None

    def __post_init__(self) -> None:
        check_positive("dt", self.dt, CostError)
        if self.positions.ndim != 3 or self.positions.shape[1] < 1:
            raise CostError(
                f"positions must have shape (B, T, d), got {tuple(self.positions.shape)}"
            )
        expected = (*self.positions.shape[:2], 4)
        if self.quaternions is not None and tuple(self.quaternions.shape) != expected:
            raise CostError(
                f"quaternions must have shape {expected}, got {tuple(self.quaternions.shape)}"
            )

    @property
    def batch(self) -> int:
        """``B``."""
        return int(self.positions.shape[0])

    @property
    def times(self) -> torch.Tensor:
        """Sample times (T,), s."""
        return self.dt * torch.arange(self.positions.shape[1], dtype=self.positions.dtype)


class CostTerm(Protocol):
    """One cost term: a value per rollout, unweighted, in SI units."""

    def __call__(self, trajectory: Trajectory) -> torch.Tensor:
        """Values (B,)."""
        ...


def _difference(positions: torch.Tensor, order: int, dt: float, name: str) -> torch.Tensor:
    if positions.shape[1] <= order:
        raise CostError(f"{name} needs at least {order + 1} samples, got {positions.shape[1]}")
    return torch.diff(positions, n=order, dim=1) / dt**order


@dataclass(frozen=True)
class Acceleration:
    """``mean_t |ÿ_t|²`` (m²/s⁴) with ``ÿ_t = (y_{t+2} - 2 y_{t+1} + y_t) / dt²``."""

    def __call__(self, trajectory: Trajectory) -> torch.Tensor:
        """Mean squared acceleration (B,)."""
        acc = _difference(trajectory.positions, 2, trajectory.dt, "the acceleration cost")
        return (acc * acc).sum(dim=2).mean(dim=1)


@dataclass(frozen=True)
class Jerk:
    """``mean_t |y⃛_t|²`` (m²/s⁶) from third differences."""

    def __call__(self, trajectory: Trajectory) -> torch.Tensor:
        """Mean squared jerk (B,)."""
        jerk = _difference(trajectory.positions, 3, trajectory.dt, "the jerk cost")
        return (jerk * jerk).sum(dim=2).mean(dim=1)


def _points(name: str, value: ArrayLike, dims: int | None = None) -> torch.Tensor:
    array = np.array(value, dtype=float)
    if array.ndim == 1:
        array = array[None]
    if array.ndim != 2 or (dims is not None and array.shape[1] != dims) or array.shape[0] < 1:
        raise CostError(f"{name} must have shape (N, d) or (d,), got {np.shape(value)}")
    if not np.all(np.isfinite(array)):
        raise CostError(f"{name} must be finite")
    return torch.as_tensor(array, dtype=DTYPE)


def _check_dims(name: str, trajectory: Trajectory, dims: int) -> None:
    if trajectory.positions.shape[2] != dims:
        raise CostError(
            f"{name} is defined in {dims} dimensions, the rollouts have "
            f"{trajectory.positions.shape[2]}"
        )


class Deviation:
    """Mean squared distance (m²) of the rollouts from a reference (the demonstration).

    Args:
        reference: (R, d) reference positions (m), sampled every ``reference_dt`` from t = 0.
        metric: ``"path"``: distance to the nearest point of the polyline through the
            reference samples (thinned to :data:`MAX_REFERENCE_POINTS`); ``"time"``: distance
            to the reference at the same time (linear interpolation, the last sample held).
        reference_dt: sampling step (s) of ``reference``; needed by ``"time"``.

    Raises:
        CostError: a bad reference, metric or step.
    """

    def __init__(
        self, reference: ArrayLike, metric: str = "path", reference_dt: float | None = None
    ) -> None:
        if metric not in ("path", "time"):
            raise CostError(f"metric must be 'path' or 'time', got {metric!r}")
        points = _points("reference", reference)
        self.metric = metric
        self.dims = int(points.shape[1])
        if metric == "time":
            if reference_dt is None:
                raise CostError("the 'time' metric needs reference_dt (s)")
            self.reference_dt = check_positive("reference_dt", reference_dt, CostError)
            self.reference = points
        else:
            keep = np.unique(np.linspace(0, len(points) - 1, MAX_REFERENCE_POINTS).round())
            self.reference = points[torch.as_tensor(keep.astype(np.int64))]

    def distances(self, trajectory: Trajectory) -> torch.Tensor:
        """Distance (m) of every sample from the reference, (B, T)."""
        _check_dims("the deviation cost", trajectory, self.dims)
        positions = trajectory.positions
        if self.metric == "time":
            return torch.linalg.vector_norm(positions - self._at_times(trajectory), dim=2)
        return _path_distance(positions.reshape(-1, self.dims), self.reference).reshape(
            positions.shape[:2]
        )

    def _at_times(self, trajectory: Trajectory) -> torch.Tensor:
        grid = self.reference_dt * np.arange(len(self.reference))
        times = trajectory.times.detach().numpy()
        columns = [np.interp(times, grid, column) for column in self.reference.numpy().T]
        return torch.as_tensor(np.stack(columns, axis=1), dtype=trajectory.positions.dtype)

    def __call__(self, trajectory: Trajectory) -> torch.Tensor:
        """Mean squared distance (B,), m²."""
        distance = self.distances(trajectory)
        return (distance * distance).mean(dim=1)


def _path_distance(points: torch.Tensor, path: torch.Tensor) -> torch.Tensor:
    """Distance (N,) of points (N, d) from the polyline through ``path`` (S + 1, d)."""
    if len(path) == 1:
        return torch.linalg.vector_norm(points - path[0], dim=1)
    start, segment = path[:-1], torch.diff(path, dim=0)
    length2 = (segment * segment).sum(dim=1)
    safe = torch.where(length2 > 0.0, length2, torch.ones_like(length2))
    chunk = max(1, CHUNK_ELEMENTS // (len(segment) * points.shape[1]))
    pieces = []
    for block in torch.split(points, chunk):
        offset = block[:, None, :] - start[None]
        along = ((offset * segment).sum(dim=2) / safe).clamp(0.0, 1.0)
        along = torch.where(length2 > 0.0, along, torch.zeros_like(along))
        nearest = offset - along[:, :, None] * segment[None]
        pieces.append(torch.linalg.vector_norm(nearest, dim=2).min(dim=1).values)
    return torch.cat(pieces)


class GoalError:
    """``|y_T - g|²`` (m²) of the last sample from the goal ``g`` (d,)."""

    def __init__(self, goal: ArrayLike) -> None:
        self.goal = _points("goal", goal)[0]

    def __call__(self, trajectory: Trajectory) -> torch.Tensor:
        """Squared final distance (B,)."""
        _check_dims("the goal cost", trajectory, len(self.goal))
        error = trajectory.positions[:, -1] - self.goal
        return (error * error).sum(dim=1)


class ViaPoint:
    """``max(0, |y(t_v) - v| - r)`` (m): distance beyond a radius from a via-point at a time.

    Args:
        point: ``v`` (d,), m.
        time: ``t_v`` (s); the sample nearest to it is used.
        radius: ``r`` >= 0 (m); inside it the cost is zero.

    Raises:
        CostError: a bad point, a negative time or radius.
    """

    def __init__(self, point: ArrayLike, time: float, radius: float = 0.0) -> None:
        self.point = _points("point", point)[0]
        self.time = check_non_negative("time", time, CostError)
        self.radius = check_non_negative("radius", radius, CostError)

    def __call__(self, trajectory: Trajectory) -> torch.Tensor:
        """Distance beyond the radius (B,)."""
        _check_dims("the via-point cost", trajectory, len(self.point))
        index = min(round(self.time / trajectory.dt), trajectory.positions.shape[1] - 1)
        distance = torch.linalg.vector_norm(trajectory.positions[:, index] - self.point, dim=1)
        return torch.relu(distance - self.radius)


class WorkspaceBounds:
    """Mean over the samples of the squared distance (m²) outside the box ``[low, high]``."""

    def __init__(self, low: ArrayLike, high: ArrayLike) -> None:
        self.low = _points("low", low)[0]
        self.high = _points("high", high, len(self.low))[0]
        if bool((self.low > self.high).any()):
            raise CostError(f"low {self.low.tolist()} exceeds high {self.high.tolist()}")

    def __call__(self, trajectory: Trajectory) -> torch.Tensor:
        """Mean squared excursion (B,)."""
        _check_dims("the workspace cost", trajectory, len(self.low))
        positions = trajectory.positions
        outside = torch.relu(self.low - positions) + torch.relu(positions - self.high)
        return (outside * outside).sum(dim=2).mean(dim=1)


class JointLimitMargin:
    r"""Squared shortfall of the joint-limit margin along the TCP path (IK with Pinocchio).

    At ``points`` samples spread evenly over each rollout the TCP pose is solved for joint
    positions ``q`` (:class:`skills.planning.ik.IKSolver`, warm-started from the previous point,
    the first from ``seed``); the normalised margin of joint ``j`` is
    ``m_j = min(q_j - l_j, u_j - q_j) / (u_j - l_j)`` in [0, 0.5] and the point's cost is
    ``(max(0, δ - min_j m_j) / δ)²`` in [0, 1], 1 for a pose IK cannot reach. The term is the
    mean over the points. Not differentiable; slow (see the module docstring).

    Args:
        model: the arm's kinematic model (world frame).
        frame_id: the TCP frame.
        seed: the start configuration (rad) of the first solve, e.g. the stored configuration
            the fine motion starts from.
        margin: ``δ`` in (0, 0.5].
        points: samples per rollout (>= 2).

    Raises:
        CostError: bad arguments, or rollouts without 3-D positions and attitudes.
    """

    def __init__(
        self,
        model: pin.Model,
        frame_id: int,
        seed: ArrayLike,
        margin: float = 0.1,
        points: int = 10,
    ) -> None:
        self.margin = check_positive("margin", margin, CostError)
        if self.margin > 0.5:
            raise CostError(f"margin must lie in (0, 0.5], got {margin}")
        self.points = check_count("points", points, CostError, minimum=2)
        self.seed = np.asarray(seed, dtype=float)
        if self.seed.shape != (model.nq,):
            raise CostError(f"seed must have shape ({model.nq},), got {self.seed.shape}")
        self.lower = np.array(model.lowerPositionLimit, dtype=float)
        self.upper = np.array(model.upperPositionLimit, dtype=float)
        self.solver = IKSolver(model, frame_id, rest=self.seed, settings=IKSettings(restarts=0))

    def __call__(self, trajectory: Trajectory) -> torch.Tensor:
        """Mean squared margin shortfall (B,), dimensionless."""
        _check_dims("the joint-limit cost", trajectory, 3)
        if trajectory.quaternions is None:
            raise CostError("the joint-limit cost needs the rollouts' attitudes")
        positions = trajectory.positions.detach().numpy()
        quaternions = trajectory.quaternions.detach().numpy()
        length = positions.shape[1]
        index = np.unique(np.linspace(0, length - 1, self.points).round().astype(int))
        span = self.upper - self.lower
        values = np.empty(trajectory.batch)
        for b in range(trajectory.batch):
            q = self.seed
            shortfalls = []
            for k in index:
                result = self.solver.solve_pose(positions[b, k], quaternions[b, k], q)
                if not result.success:
                    shortfalls.append(1.0)
                    continue
                q = result.q
                margin = float(np.min(np.minimum(q - self.lower, self.upper - q) / span))
                shortfalls.append((max(0.0, self.margin - margin) / self.margin) ** 2)
            values[b] = float(np.mean(shortfalls))
        return torch.as_tensor(values, dtype=trajectory.positions.dtype)


@dataclass(frozen=True)
class CostBreakdown:
    """Weighted cost components of a batch of rollouts; the total is their sum.

    Attributes:
        components: name -> weighted values (B,).
    """

    components: Mapping[str, torch.Tensor]

    @property
    def total(self) -> torch.Tensor:
        """``Σ_c w_c J_c`` (B,)."""
        values = list(self.components.values())
        total = values[0]
        for value in values[1:]:
            total = total + value
        return total

    def detached(self) -> CostBreakdown:
        """The same values without autograd history."""
        return CostBreakdown({name: value.detach() for name, value in self.components.items()})


class CompositeCost:
    """A weighted sum of named cost terms.

    Args:
        terms: name -> (weight >= 0, term); names must be identifiers.

    Raises:
        CostError: no terms, a bad name or a negative or non-finite weight.
    """

    def __init__(self, terms: Mapping[str, tuple[float, CostTerm]]) -> None:
        if not terms:
            raise CostError("a composite cost needs at least one term")
        self.weights: dict[str, float] = {}
        self.terms: dict[str, CostTerm] = {}
        for name, (weight, term) in terms.items():
            if not name.isidentifier():
                raise CostError(f"cost names must be identifiers, got {name!r}")
            self.weights[name] = check_non_negative(f"weight of {name!r}", weight, CostError)
            self.terms[name] = term

    @property
    def names(self) -> list[str]:
        """The component names, in order."""
        return list(self.terms)

    def __call__(self, trajectory: Trajectory) -> CostBreakdown:
        """Every weighted component (B,) of the rollouts."""
        components = {}
        for name, term in self.terms.items():
            value = term(trajectory)
            if value.shape != (trajectory.batch,):
                raise CostError(f"term {name!r} returned shape {tuple(value.shape)}")
            components[name] = self.weights[name] * value
        return CostBreakdown(components)
