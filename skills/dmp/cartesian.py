"""Cartesian DMP: a position DMP and a unit-quaternion orientation DMP over one phase.

The end-effector pose is a position ``p`` (m, world frame) and an attitude ``q`` (unit quaternion,
w-x-y-z, world frame). Both follow the transformation system of :mod:`skills.dmp.position`,
driven by one canonical system (:mod:`skills.dmp.canonical`); the orientation error is the
rotation vector ``2 log(g ⊗ q̄)`` (:mod:`skills.dmp.orientation`, Ude et al. 2014).

Parameter layout (shared by the numpy integrator and the torch one in :mod:`skills.dmp.batch`):
``weights`` has shape (6, n_basis), rows x, y, z, rx, ry, rz; the flat vector for policy search
is ``weights.ravel()`` (row-major). With the default ``Formulation.HOFFMANN2009`` the weights are
in metres (rows 0-2) and radians (rows 3-5).

This module holds the DMP's parameters and their validation. Its methods that learn, run and
store it are written, with their maths, in their own modules:

- :meth:`CartesianDMP.fit`: :mod:`skills.dmp.learning` (one demonstration -> a DMP);
- :meth:`CartesianDMP.rollout`: :mod:`skills.dmp.rollout` (open loop, sampled poses);
- :meth:`CartesianDMP.begin` and :meth:`CartesianDMP.step`: :mod:`skills.dmp.online` (closed
  loop with phase stopping; the state type :class:`~skills.dmp.online.CartesianDMPState`);
- :meth:`CartesianDMP.header`, :meth:`CartesianDMP.save` and :meth:`CartesianDMP.load`:
  :mod:`skills.dmp.dmp_file` (npz + JSON header).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from skills.dmp import dmp_file, learning, online
from skills.dmp import position as transformation
from skills.dmp import rollout as open_loop
from skills.dmp.arguments import (
    N_DIMS,
    check_formulation,
    check_position,
    check_quaternion,
    weight_array,
)
from skills.dmp.canonical import (
    DEFAULT_ALPHA_X,
    DEFAULT_OVERLAP,
    CanonicalSystem,
    DMPError,
    PhaseBasis,
    check_array,
    check_positive,
)
from skills.dmp.position import DEFAULT_ALPHA, Formulation, Gains

FloatArray = NDArray[np.float64]


class CartesianDMP:
    """Discrete Cartesian DMP (position + unit-quaternion orientation), world frame.

    Args:
        weights: forcing-term weights (6, n_basis) or the flat (6 n_basis,) vector.
        start_position: demonstrated start position (3,), m.
        start_quaternion: demonstrated start attitude (4,), w-x-y-z.
        goal_position: demonstrated goal position (3,), m.
        goal_quaternion: demonstrated goal attitude (4,), w-x-y-z.
        tau: temporal scaling ``τ`` (s), the duration of the demonstration.
        alpha: damping gain ``α`` of the transformation system.
        beta: stiffness ratio ``β``; None selects ``α / 4`` (critically damped).
        alpha_x: decay rate of the canonical system.
        formulation: how the forcing term enters (:class:`Formulation`).
        basis_overlap: value of a basis function at the neighbouring centre, in (0, 1).

    Raises:
        DMPError: for any invalid argument, naming it and what is accepted.
    """

    def __init__(
        self,
        weights: ArrayLike,
        start_position: ArrayLike,
        start_quaternion: ArrayLike,
        goal_position: ArrayLike,
        goal_quaternion: ArrayLike,
        tau: float,
        *,
        alpha: float = DEFAULT_ALPHA,
        beta: float | None = None,
        alpha_x: float = DEFAULT_ALPHA_X,
        formulation: Formulation | str = Formulation.HOFFMANN2009,
        basis_overlap: float = DEFAULT_OVERLAP,
    ) -> None:
        alpha = check_positive("alpha", alpha)
        self._gains = Gains(alpha, alpha / 4.0 if beta is None else beta)
        self._canonical = CanonicalSystem(alpha_x)
        flat = weight_array(weights)
        if flat.ndim == 2:
            n_basis = flat.shape[1]
        elif flat.ndim == 1 and flat.size % N_DIMS == 0:
            n_basis = flat.size // N_DIMS
        else:
            raise DMPError(
                f"weights must have shape (6, n_basis) or (6 n_basis,), got {flat.shape}"
            )
        self._basis = PhaseBasis(n_basis, self._canonical.alpha_x, basis_overlap)
        self._formulation = check_formulation(formulation)
        self._tau = check_positive("tau", tau, "s")
        self._start_position = check_position("start_position", start_position)
        self._start_quaternion = check_quaternion("start_quaternion", start_quaternion)
        self._goal_position = check_position("goal_position", goal_position)
        self._goal_quaternion = check_quaternion("goal_quaternion", goal_quaternion)
        self.weights = weights

    fit = classmethod(learning.fit)
    rollout = open_loop.rollout
    begin = online.begin
    step = online.step
    header = dmp_file.header
    save = dmp_file.save
    load = classmethod(dmp_file.load)

    def with_weights(self, weights: ArrayLike) -> CartesianDMP:
        """A copy of this DMP with other forcing-term weights and everything else the same.

        Args:
            weights: the new weights, (6, n_basis) or the flat (6 n_basis,) vector, with this
                DMP's ``n_basis``.

        Raises:
            DMPError: weights of another shape, not numeric or not finite.
        """
        array = weight_array(weights)
        n = self.n_basis
        if array.shape not in ((N_DIMS, n), (N_DIMS * n,)):
            raise DMPError(
                f"weights must have shape ({N_DIMS}, {n}) or ({N_DIMS * n},), got {array.shape}"
            )
        return type(self)(
            array,
            self.start_position,
            self.start_quaternion,
            self.goal_position,
            self.goal_quaternion,
            self.tau,
            alpha=self.alpha,
            beta=self.beta,
            alpha_x=self.alpha_x,
            formulation=self.formulation,
            basis_overlap=self.basis_overlap,
        )

    @property
    def weights(self) -> FloatArray:
        """Forcing-term weights (6, n_basis), rows x, y, z, rx, ry, rz (a copy)."""
        return self._weights.copy()

    @weights.setter
    def weights(self, value: ArrayLike) -> None:
        array = weight_array(value)
        n = self.n_basis
        if array.shape == (N_DIMS * n,):
            array = array.reshape(N_DIMS, n)
        self._weights = check_array(
            "weights", array, (N_DIMS, n), "shape (6, n_basis) or (6 n_basis,)"
        )

    @property
    def n_basis(self) -> int:
        """Basis functions per dimension."""
        return self._basis.n_basis

    @property
    def tau(self) -> float:
        """Temporal scaling ``τ`` (s): the duration of the demonstrated movement."""
        return self._tau

    @property
    def alpha(self) -> float:
        """Damping gain ``α``."""
        return self._gains.alpha

    @property
    def beta(self) -> float:
        """Stiffness ratio ``β``."""
        return self._gains.beta

    @property
    def alpha_x(self) -> float:
        """Decay rate ``α_x`` of the canonical system."""
        return self._canonical.alpha_x

    @property
    def formulation(self) -> Formulation:
        """How the forcing term enters the transformation system."""
        return self._formulation

    @property
    def basis_overlap(self) -> float:
        """Value of a basis function at the neighbouring centre."""
        return self._basis.overlap

    @property
    def basis(self) -> PhaseBasis:
        """The forcing term's basis functions."""
        return self._basis

    @property
    def gains(self) -> Gains:
        """Gains of the transformation system."""
        return self._gains

    @property
    def canonical(self) -> CanonicalSystem:
        """The canonical system."""
        return self._canonical

    @property
    def start_position(self) -> FloatArray:
        """Demonstrated start position (3,), m, world frame."""
        return self._start_position.copy()

    @property
    def start_quaternion(self) -> FloatArray:
        """Demonstrated start attitude (4,), w-x-y-z, world frame."""
        return self._start_quaternion.copy()

    @property
    def goal_position(self) -> FloatArray:
        """Demonstrated goal position (3,), m, world frame."""
        return self._goal_position.copy()

    @property
    def goal_quaternion(self) -> FloatArray:
        """Demonstrated goal attitude (4,), w-x-y-z, world frame."""
        return self._goal_quaternion.copy()

    def _resolve(
        self,
        start_position: ArrayLike | None = None,
        start_quaternion: ArrayLike | None = None,
        goal_position: ArrayLike | None = None,
        goal_quaternion: ArrayLike | None = None,
        tau: float | None = None,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, float]:
        """Checked start and goal pose and ``τ`` of a run; None selects the demonstrated value.

        Returns:
            ``(start_position, start_quaternion, goal_position, goal_quaternion, tau)``.
        """

        def pick(
            value: ArrayLike | None,
            default: FloatArray,
            check: Callable[[str, ArrayLike], FloatArray],
            name: str,
        ) -> FloatArray:
            return default if value is None else check(name, value)

        return (
            pick(start_position, self._start_position, check_position, "start_position"),
            pick(start_quaternion, self._start_quaternion, check_quaternion, "start_quaternion"),
            pick(goal_position, self._goal_position, check_position, "goal_position"),
            pick(goal_quaternion, self._goal_quaternion, check_quaternion, "goal_quaternion"),
            self._tau if tau is None else check_positive("tau", tau, "s"),
        )

    def _forcing_inputs(
        self, forcing: FloatArray, phase: FloatArray | float, start_error: FloatArray
    ) -> FloatArray:
        """Forcing inputs ``u = s ⊙ f - o x`` (see :class:`Formulation`), broadcasting."""
        scale = transformation.forcing_scale(self._formulation, self._gains, start_error)
        offset = transformation.forcing_offset(self._formulation, self._gains, start_error)
        return scale * forcing - offset * phase
