"""Transformation system of a discrete DMP, written in error coordinates.

For the position part of a Cartesian DMP the error is ``e = g - y`` (m, world frame) from the
position ``y`` to the goal ``g`` and the velocity is ``v = ẏ`` (m/s). With the stiffness
``K = α β`` and damping ``D = α`` (critically damped for ``β = α / 4``) the system is

    τ² v̇ = K e - D τ v + u(x),        ẏ = v,

which is Ijspeert et al. (2013)'s ``τ ż = α(β(g - y) - z) + f`` with ``z = τ ẏ``. The orientation
part (:mod:`skills.dmp.orientation`) obeys the same law with ``e = 2 log(g ⊗ q̄)`` (rad) and the
angular velocity ``ω`` (rad/s). The forcing input ``u = s ⊙ f(x) - o x`` depends on the
:class:`Formulation`.

Both integrators (numpy and :mod:`skills.dmp.batch`) use one semi-implicit (symplectic) Euler
scheme with step ``h``:

    v[k+1] = v[k] + h a[k],    y[k+1] = y[k] + h v[k+1],    a[k] = (K e[k] - D τ v[k] + u[k]) / τ².

:func:`inputs_from_motion` inverts it exactly, so fitting a sampled trajectory that the DMP can
represent recovers it to rounding error.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import TYPE_CHECKING, TypeVar

import numpy as np
from numpy.typing import NDArray
from scipy.signal import lfilter

from skills.dmp.canonical import check_positive

if TYPE_CHECKING:
    import torch

FloatArray = NDArray[np.float64]
ArrayT = TypeVar("ArrayT", "NDArray[np.float64]", "torch.Tensor")
"""A numpy array or a torch tensor: the forcing maps serve both integrators."""

DEFAULT_ALPHA = 25.0
"""Damping gain ``α``; with ``β = α / 4`` the unforced system is critically damped."""


class Formulation(enum.StrEnum):
    """How the learnt forcing term ``f(x)`` enters the transformation system.

    ``HOFFMANN2009`` (default), after Hoffmann et al. (2009) "Biologically-inspired dynamical
    systems for movement generation" and Pastor et al. (2009):

        u = K f(x) - K (g - y₀) x,

    so ``f`` is in the units of the state (m or rad) and ``u = s ⊙ f - o x`` with ``s = K``,
    ``o = K (g - y₀)``. A goal change adds a smooth, monotone
    offset to the demonstrated path: the deviation from the demonstration is a critically
    damped response to ``Δg (1 - x)`` and cannot overshoot or mirror.

    ``IJSPEERT2013`` (Ijspeert et al. 2013, the "classic" scaling):

        u = (g - y₀) ⊙ f(x),

    so ``f`` is relative to the demonstrated displacement (``s = g - y₀``, ``o = 0``). A goal
    change scales the shape of each dimension by ``(g - y₀) / (g_demo - y₀_demo)``: a dimension
    that barely moved in the demonstration is amplified without bound and a sign change
    mirrors it.

    The default is ``HOFFMANN2009``: a fine skill taught once is re-targeted to goals that
    perception reports tens of centimetres away from the demonstrated one, where the classic
    scaling distorts the approach (see ``tests/skills/dmp/test_cartesian.py``).
    """

    HOFFMANN2009 = "hoffmann2009"
    IJSPEERT2013 = "ijspeert2013"


@dataclass(frozen=True)
class Gains:
    """Gains of the transformation system (dimensionless).

    Attributes:
        alpha: damping gain ``α`` (> 0).
        beta: stiffness ratio ``β`` (> 0); ``α / 4`` is critically damped.
    """

    alpha: float = DEFAULT_ALPHA
    beta: float = DEFAULT_ALPHA / 4.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "alpha", check_positive("alpha", self.alpha))
        object.__setattr__(self, "beta", check_positive("beta", self.beta))

    @property
    def stiffness(self) -> float:
        """``K = α β``."""
        return self.alpha * self.beta

    @property
    def damping(self) -> float:
        """``D = α``."""
        return self.alpha


def forcing_scale(formulation: Formulation, gains: Gains, start_error: ArrayT) -> ArrayT:
    """Scale ``s`` in the forcing input ``u = s ⊙ f(x) - o x``.

    Args:
        formulation: how ``f`` enters the system.
        gains: the transformation-system gains.
        start_error: ``e₀ = g - y₀`` per dimension (m or rad), a numpy array or torch tensor.

    Returns:
        ``K`` (HOFFMANN2009) or ``e₀`` (IJSPEERT2013), shaped like ``start_error``.
    """
    if formulation is Formulation.IJSPEERT2013:
        return start_error
    return gains.stiffness + 0.0 * start_error


def forcing_offset(formulation: Formulation, gains: Gains, start_error: ArrayT) -> ArrayT:
    """Offset ``o`` in the forcing input ``u = s ⊙ f(x) - o x``.

    Returns:
        ``K e₀`` (HOFFMANN2009) or zero (IJSPEERT2013), shaped like ``start_error``.
    """
    if formulation is Formulation.IJSPEERT2013:
        return 0.0 * start_error
    return gains.stiffness * start_error


def acceleration(
    gains: Gains, tau: float, error: FloatArray, velocity: FloatArray, inputs: FloatArray
) -> FloatArray:
    """Acceleration ``a = (K e - D τ v + u) / τ²`` (m/s² or rad/s²)."""
    return (gains.stiffness * error - gains.damping * tau * velocity + inputs) / tau**2


def integrate(
    gains: Gains,
    tau: float,
    dt: float,
    start_error: FloatArray,
    inputs: FloatArray,
) -> FloatArray:
    """Roll the linear system out from rest for ``len(inputs)`` semi-implicit Euler steps.

    The scheme is linear and time-invariant, so it runs as one second-order recursive filter per
    dimension (``scipy.signal.lfilter``) instead of a Python loop:

        e[k+1] = (2 - hD/τ - h²K/τ²) e[k] - (1 - hD/τ) e[k-1] - (h²/τ²) u[k],

    started at rest, i.e. from the virtual sample ``e[-1] = e[0]``.

    Args:
        gains: the transformation-system gains.
        tau: temporal scaling ``τ`` (s).
        dt: step ``h`` (s).
        start_error: ``e[0]`` of shape (d,).
        inputs: ``u[k]`` for k = 0 .. T-2, shape (T-1, d).

    Returns:
        Errors ``e`` of shape (T, d).
    """
    damp = 1.0 - dt * gains.damping / tau
    a1 = 2.0 - dt * gains.damping / tau - dt**2 * gains.stiffness / tau**2
    b0 = -(dt**2) / tau**2
    initial = np.stack(((a1 - damp) * start_error, -damp * start_error))
    errors, _ = lfilter([b0], [1.0, -a1, damp], inputs, axis=0, zi=initial)
    return np.concatenate((start_error[None], errors))


def inputs_from_motion(
    gains: Gains, tau: float, dt: float, error: FloatArray, velocity: FloatArray
) -> FloatArray:
    """Forcing inputs that make :func:`integrate` reproduce a sampled motion exactly.

    Args:
        gains: the transformation-system gains.
        tau: temporal scaling ``τ`` (s).
        dt: sampling step ``h`` (s).
        error: ``e[k]`` of shape (N, d).
        velocity: ``v[k]`` of shape (N, d), with ``v[k]`` the backward difference that the
            scheme uses (``v[k] = (y[k] - y[k-1]) / h`` for a position).

    Returns:
        ``u[k]`` for k = 0 .. N-2, shape (N-1, d).
    """
    accel = np.diff(velocity, axis=0) / dt
    return tau**2 * accel - gains.stiffness * error[:-1] + gains.damping * tau * velocity[:-1]
