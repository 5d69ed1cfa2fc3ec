"""Learning a Cartesian DMP from one demonstration: the method :meth:`CartesianDMP.fit`.

:func:`fit` is :meth:`CartesianDMP.fit <skills.dmp.cartesian.CartesianDMP.fit>`: it runs the
pipeline of :mod:`skills.dmp.fit` (check, resample, low-pass filter (zero-phase Butterworth,
10 Hz by default), hold at the end, ridge regression of the weights) and builds the DMP with
the demonstration's first pose as its start, its last pose (or the given one) as its goal and
its duration as ``τ``. Positions are in metres, attitudes unit quaternions w-x-y-z, both in the
world frame; times in seconds.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from numpy.typing import ArrayLike

from skills.dmp.arguments import check_formulation, check_position, check_quaternion
from skills.dmp.canonical import (
    DEFAULT_ALPHA_X,
    DEFAULT_OVERLAP,
    CanonicalSystem,
    PhaseBasis,
    check_positive,
)
from skills.dmp.fit import (
    DEFAULT_CUTOFF_HZ,
    DEFAULT_FILTER_ORDER,
    DEFAULT_REGULARISATION,
    check_samples,
    fit_weights,
    hold_at_end,
    low_pass,
    resample,
)
from skills.dmp.position import DEFAULT_ALPHA, Formulation, Gains

if TYPE_CHECKING:
    from skills.dmp.cartesian import CartesianDMP


def fit(
    cls: type[CartesianDMP],
    t: ArrayLike,
    position: ArrayLike,
    quaternion: ArrayLike,
    n_basis: int = 15,
    *,
    dt: float | None = None,
    cutoff_hz: float | None = DEFAULT_CUTOFF_HZ,
    filter_order: int = DEFAULT_FILTER_ORDER,
    regularisation: float = DEFAULT_REGULARISATION,
    alpha: float = DEFAULT_ALPHA,
    beta: float | None = None,
    alpha_x: float = DEFAULT_ALPHA_X,
    formulation: Formulation | str = Formulation.HOFFMANN2009,
    basis_overlap: float = DEFAULT_OVERLAP,
    goal_position: ArrayLike | None = None,
    goal_quaternion: ArrayLike | None = None,
    end_hold: float = 0.0,
) -> CartesianDMP:
    """Fit a DMP to one demonstration (see :mod:`skills.dmp.fit`).

    Args:
        t: sample times (N,), s, strictly increasing (any spacing).
        position: positions (N, 3), m, world frame.
        quaternion: unit quaternions (N, 4), w-x-y-z, world frame (signs may jump).
        n_basis: basis functions per dimension (>= 1).
        dt: resampling step (s); None keeps the number of samples. Rolling out with the
            same step reproduces a representable trajectory exactly.
        cutoff_hz: cut-off (Hz) of the zero-phase Butterworth low-pass applied after
            resampling and before the finite differences (:func:`skills.dmp.fit.low_pass`);
            default :data:`~skills.dmp.fit.DEFAULT_CUTOFF_HZ` (10 Hz), which keeps sensor
            noise from winding up the forcing term. None fits the samples unfiltered (exact
            reproduction of a trajectory the DMP can represent).
        filter_order: Butterworth order of that filter (default 2; doubled by the zero-phase
            pass).
        regularisation: ridge coefficient ``λ`` >= 0.
        alpha: damping gain ``α``.
        beta: stiffness ratio ``β``; None selects ``α / 4``.
        alpha_x: decay rate of the canonical system.
        formulation: how the forcing term enters (:class:`Formulation`).
        basis_overlap: basis-function overlap in (0, 1).
        goal_position: attractor position (3,), m; None takes the last sample.
        goal_quaternion: attractor attitude (4,); None takes the last sample.
        end_hold: seconds (>= 0) of the last (filtered) pose at rest appended before the
            fit (:func:`skills.dmp.fit.hold_at_end`), for demonstrations that do not end
            at rest.

    Returns:
        The fitted DMP with ``τ`` equal to the demonstration's duration plus ``end_hold``.

    Raises:
        DMPError: for invalid samples or arguments, naming what was wrong.
    """
    t, position, quaternion = check_samples(t, position, quaternion)
    samples = resample(t, position, quaternion, dt)
    if cutoff_hz is not None:
        samples = low_pass(samples, cutoff_hz, filter_order)
    samples = hold_at_end(samples, end_hold)
    goal_p = (
        samples.position[-1]
        if goal_position is None
        else check_position("goal_position", goal_position)
    )
    goal_q = (
        samples.quaternion[-1]
        if goal_quaternion is None
        else check_quaternion("goal_quaternion", goal_quaternion)
    )
    alpha = check_positive("alpha", alpha)
    gains = Gains(alpha, alpha / 4.0 if beta is None else beta)
    canonical = CanonicalSystem(alpha_x)
    formulation = check_formulation(formulation)
    basis = PhaseBasis(n_basis, canonical.alpha_x, basis_overlap)
    weights = fit_weights(
        samples, basis, canonical, gains, formulation, goal_p, goal_q, regularisation
    )
    return cls(
        weights,
        samples.position[0],
        samples.quaternion[0],
        goal_p,
        goal_q,
        samples.duration,
        alpha=gains.alpha,
        beta=gains.beta,
        alpha_x=canonical.alpha_x,
        formulation=formulation,
        basis_overlap=basis_overlap,
    )
