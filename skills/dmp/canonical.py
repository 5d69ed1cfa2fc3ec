"""The phase of a discrete DMP: canonical system and the forcing term's basis functions.

After Ijspeert et al. (2013), "Dynamical Movement Primitives: Learning Attractor Models for Motor
Behaviors", Neural Computation 25(2). The phase ``x`` replaces time; it starts at 1 and decays
exponentially,

    τ ẋ = -α_x x        =>        x(t) = exp(-α_x t / τ),

with the temporal scaling ``τ`` (seconds; the duration of the demonstration). The forcing term
is a weighted sum of normalised Gaussian basis functions of ``x``, gated by ``x`` so that it
vanishes as the movement ends:

    f(x) = Σ_i φ_i(x) w_i,      φ_i(x) = x ψ_i(x) / Σ_j ψ_j(x),      ψ_i(x) = exp(-h_i (x - c_i)²).

The centres ``c_i`` are spaced evenly in time over ``[0, τ]`` (``c_i = exp(-α_x i / (n - 1))``)
and each width ``h_i`` follows from the spacing so that ``ψ_i`` has fallen to ``overlap`` at the
next centre.

This module also defines :class:`DMPError`, raised by every DMP module, and the argument checks
they share.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from skills.errors import SkillsError

FloatArray = NDArray[np.float64]

DEFAULT_ALPHA_X = math.log(100.0)
"""Decay of the canonical system: the phase has fallen to 0.01 when ``t = τ``."""

DEFAULT_OVERLAP = 0.5
"""Value of a basis function at the neighbouring centre (relative to its peak)."""


class DMPError(SkillsError, ValueError):
    """Invalid argument or data given to a DMP: the message names it and what is accepted."""


def check_positive(name: str, value: float, unit: str = "") -> float:
    """Return ``value`` as a float after checking that it is finite and > 0.

    Raises:
        DMPError: naming ``name``, the value found and the accepted range.
    """
    number = float(value)
    if not math.isfinite(number) or number <= 0.0:
        suffix = f" {unit}" if unit else ""
        raise DMPError(f"{name} must be a finite number > 0{suffix}, got {value!r}")
    return number


def check_array(name: str, value: ArrayLike, shape: tuple[int, ...], unit: str) -> FloatArray:
    """Return ``value`` as a float64 copy after checking its shape and that it is finite.

    Args:
        name: the argument, for the message.
        value: array-like input.
        shape: the expected shape; ``-1`` accepts any length along that axis.
        unit: the unit of the values, for the message (e.g. ``"m"``).

    Raises:
        DMPError: naming the argument, the shape or the first non-finite entry.
    """
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DMPError(f"{name} must be numeric ({unit}), got {type(value).__name__}") from exc
    expected = "(" + ", ".join("N" if n < 0 else str(n) for n in shape) + ")"
    matches = array.ndim == len(shape) and all(
        n < 0 or n == m for n, m in zip(shape, array.shape, strict=True)
    )
    if not matches:
        raise DMPError(f"{name} must have shape {expected} ({unit}), got {array.shape}")
    if not np.isfinite(array).all():
        index = tuple(int(i) for i in np.argwhere(~np.isfinite(array))[0])
        raise DMPError(f"{name} must be finite ({unit}), entry {index} is {array[index]}")
    return array


def check_unit_quaternions(name: str, quaternion: FloatArray, tolerance: float = 1e-6) -> None:
    """Check that quaternions (..., 4, w-x-y-z) have unit norm within ``tolerance``.

    Raises:
        DMPError: naming the first quaternion whose norm is off and the tolerance.
    """
    norm = np.linalg.norm(quaternion, axis=-1)
    bad = np.abs(norm - 1.0) > tolerance
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0]) if norm.ndim else ()
        raise DMPError(
            f"{name} must be unit quaternions (w, x, y, z) within {tolerance:g}; "
            f"entry {index} has norm {float(norm[index]):.9g}"
        )


@dataclass(frozen=True)
class CanonicalSystem:
    """Exponential canonical system ``τ ẋ = -α_x x`` with ``x(0) = 1``.

    Attributes:
        alpha_x: decay rate ``α_x`` (dimensionless, > 0).
    """

    alpha_x: float = DEFAULT_ALPHA_X

    def __post_init__(self) -> None:
        object.__setattr__(self, "alpha_x", check_positive("alpha_x", self.alpha_x))

    def phase(self, t: ArrayLike, tau: float) -> FloatArray:
        """Phase ``x(t) = exp(-α_x t / τ)`` at times ``t`` (s) for the temporal scaling ``τ``."""
        return np.exp(-self.alpha_x * np.asarray(t, dtype=float) / tau)

    def decay(self, dt: float, tau: float) -> float:
        """Factor ``exp(-α_x dt / τ)`` by which the phase shrinks over one step ``dt`` (s).

        The canonical system is linear, so this exact update is used by every integrator; under
        phase stopping ``τ`` is the effective temporal scaling of that step.
        """
        return math.exp(-self.alpha_x * dt / tau)


@dataclass(frozen=True)
class PhaseBasis:
    """Gated, normalised Gaussian basis functions ``φ_i(x)`` of the phase.

    Attributes:
        n_basis: number of basis functions per dimension (>= 1).
        alpha_x: decay rate of the canonical system that places the centres.
        overlap: value in (0, 1) of a basis function at the neighbouring centre.
        centres: the centres ``c_i`` in phase units, shape (n_basis,).
        widths: the widths ``h_i``, shape (n_basis,).
    """

    n_basis: int
    alpha_x: float = DEFAULT_ALPHA_X
    overlap: float = DEFAULT_OVERLAP
    centres: FloatArray = field(init=False, repr=False)
    widths: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if isinstance(self.n_basis, bool) or not isinstance(self.n_basis, int | np.integer):
            raise DMPError(f"n_basis must be an integer >= 1, got {self.n_basis!r}")
        if self.n_basis < 1:
            raise DMPError(f"n_basis must be an integer >= 1, got {self.n_basis}")
        object.__setattr__(self, "n_basis", int(self.n_basis))
        check_positive("alpha_x", self.alpha_x)
        if not 0.0 < float(self.overlap) < 1.0:
            raise DMPError(f"overlap must lie in (0, 1), got {self.overlap!r}")
        if self.n_basis == 1:
            centres = np.ones(1)
            widths = np.ones(1)
        else:
            centres = np.exp(-self.alpha_x * np.linspace(0.0, 1.0, self.n_basis))
            spacing = np.diff(centres)
            widths = np.log(1.0 / self.overlap) / spacing**2
            widths = np.append(widths, widths[-1])
        object.__setattr__(self, "centres", centres)
        object.__setattr__(self, "widths", widths)

    def __call__(self, x: ArrayLike) -> FloatArray:
        """Values ``φ_i(x)`` of shape (..., n_basis) at phases ``x`` of shape (...)."""
        x = np.asarray(x, dtype=float)[..., None]
        logits = -self.widths * (x - self.centres) ** 2
        activation = np.exp(logits - logits.max(axis=-1, keepdims=True))
        return x * activation / activation.sum(axis=-1, keepdims=True)

    def at(self, x: float) -> FloatArray:
        """Values ``φ_i(x)`` (n_basis,) at one phase ``x``: :meth:`__call__`'s operations in
        its order on one number (the same values to the bit, for the 1 kHz online step)."""
        offsets = x - self.centres
        logits = -self.widths * (offsets * offsets)
        activation = np.exp(logits - np.maximum.reduce(logits))
        return x * activation / np.add.reduce(activation)
