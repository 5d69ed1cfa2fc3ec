"""Smoothing of controller targets and shaping of the commanded torque.

Targets (gains, references, wrenches) are never applied at once: once per control cycle each
filtered value moves a fraction ``α`` of the way towards its target,

.. math::  x_{k+1} = x_k + α\\,(x^* - x_k), \\qquad α \\in (0, 1],

a first-order low-pass with time constant :math:`T = -Δt / \\ln(1 - α)` (about
:math:`Δt/α` for small ``α``); ``α = 1`` disables the filter. Orientations follow the same law on
the unit sphere, by spherical linear interpolation :math:`q_{k+1} = \\mathrm{slerp}(q_k, q^*, α)`.

The commanded torque is then rate-limited and saturated per joint,

.. math::

    τ_k = \\mathrm{sat}_{±τ_{max}}\\big(τ_{k-1} + \\mathrm{sat}_{±Δτ_{max}}(τ - τ_{k-1})\\big),

so that :math:`|τ_k - τ_{k-1}| \\le Δτ_{max}` (N·m per cycle) and :math:`|τ_k| \\le τ_{max}` (N·m)
hold at every cycle (the saturation is a projection onto a box containing :math:`τ_{k-1}`, so it
never enlarges the step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from hybrid_env.control.errors import GainError, check_scalar, check_vector


def filter_factor(time_constant: float, dt: float = 0.001) -> float:
    """The per-cycle factor ``α = 1 - exp(-dt / T)`` of a first-order filter.

    Args:
        time_constant: the filter's time constant ``T`` (s); 0 gives ``α = 1`` (no filtering).
        dt: the control period (s).

    Raises:
        GainError: a negative or non-finite time constant, or a non-positive period.
    """
    if not (math.isfinite(time_constant) and time_constant >= 0.0):
        raise GainError(f"time_constant must be a finite number >= 0 s, got {time_constant!r}")
    if not (math.isfinite(dt) and dt > 0.0):
        raise GainError(f"dt must be a finite number > 0 s, got {dt!r}")
    return 1.0 if time_constant == 0.0 else 1.0 - math.exp(-dt / time_constant)


@dataclass(frozen=True)
class FilterFactors:
    """Per-cycle filter factors ``α`` in (0, 1]; 1 applies a new target at once.

    The defaults, at a 1 kHz control rate, give time constants of about 10 ms (reference),
    200 ms (gains, nullspace configuration) and 20 ms (wrench).

    Attributes:
        reference: reference pose and twist (Cartesian) or joint reference (joint impedance).
        gains: stiffnesses and damping ratios, the nullspace ones included.
        nullspace: the nullspace configuration.
        wrench: the commanded wrench.
    """

    reference: float = 0.1
    gains: float = 0.005
    nullspace: float = 0.005
    wrench: float = 0.05

    def __post_init__(self) -> None:
        for name in ("reference", "gains", "nullspace", "wrench"):
            check_scalar(
                f"filter factor {name!r}",
                getattr(self, name),
                lower=0.0,
                upper=1.0,
                lower_open=True,
                unit="per control cycle",
            )

    @classmethod
    def unfiltered(cls) -> FilterFactors:
        """Factors that apply every new target at the next cycle (``α = 1`` everywhere)."""
        return cls(reference=1.0, gains=1.0, nullspace=1.0, wrench=1.0)


class FirstOrderFilter:
    """Element-wise first-order filter ``x ← x + α ⊙ (x* − x)`` over one flat vector.

    Controllers lay all their filtered quantities out in one vector and work on views of
    :attr:`value` and :attr:`target`, so one cycle costs three vector operations.

    Args:
        factor: ``α`` per element, each in (0, 1].

    Attributes:
        value: the filtered values (write through views to initialise them).
        target: the targets the values approach.
    """

    def __init__(self, factor: np.ndarray) -> None:
        self._factor = check_vector(
            "factor", factor, len(factor), lower=0.0, upper=1.0, lower_open=True
        )
        self.value = np.zeros(len(factor))
        self.target = np.zeros(len(factor))
        self._scratch = np.zeros(len(factor))

    def step(self) -> None:
        """Advance the filtered values by one control cycle."""
        np.subtract(self.target, self.value, out=self._scratch)
        self._scratch *= self._factor
        self.value += self._scratch

    @property
    def kernel_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The filter's own value, target and factor arrays (not copies), for compiled kernels
        that step the filter in place."""
        return self.value, self.target, self._factor

    def settle(self) -> None:
        """Set every filtered value to its target."""
        self.value[:] = self.target

    def converged(self, tolerance: float = 1e-9) -> bool:
        """Whether every value is within ``tolerance · (1 + max |target|)`` of its target."""
        np.subtract(self.target, self.value, out=self._scratch)
        np.abs(self._scratch, out=self._scratch)
        return bool(self._scratch.max() <= tolerance * (1.0 + np.abs(self.target).max()))


def slerp_step(current: np.ndarray, target: np.ndarray, factor: float, scratch: np.ndarray) -> None:
    """One cycle of the orientation filter, in place: ``current ← slerp(current, target, α)``.

    With the rotation vector :math:`r = \\log(q^{-1} q^*)` (shortest path, |r| ≤ π),
    :math:`q ← q \\exp(α r)`.

    Args:
        current: unit quaternion (w, x, y, z), updated in place.
        target: unit quaternion (w, x, y, z) approached.
        factor: ``α`` in (0, 1].
        scratch: a float array of shape (3,) used for the rotation vector.
    """
    mujoco.mju_subQuat(scratch, target, current)
    mujoco.mju_quatIntegrate(current, scratch, factor)


class TorqueLimiter:
    """Per-joint torque-rate limit and saturation of the commanded torque.

    Args:
        torque_limit: the largest torque magnitude per joint (N·m), > 0.
        delta_tau_max: the largest change per control cycle per joint (N·m per cycle), > 0;
            ``inf`` disables the rate limit.

    Raises:
        GainError: non-positive or NaN limits, or mismatched lengths.
    """

    def __init__(self, torque_limit: np.ndarray, delta_tau_max: float | np.ndarray) -> None:
        n = len(torque_limit)
        self._upper = check_vector(
            "torque_limit", torque_limit, n, lower=0.0, lower_open=True, unit="N·m"
        )
        self._lower = -self._upper
        self._step_upper = check_vector(
            "delta_tau_max",
            delta_tau_max,
            n,
            lower=0.0,
            lower_open=True,
            allow_inf=True,
            unit="N·m per cycle",
        )
        self._step_lower = -self._step_upper
        self._last = np.zeros(n)
        self._step = np.zeros(n)

    @property
    def torque_limit(self) -> np.ndarray:
        """The torque limits (N·m)."""
        return self._upper.copy()

    @property
    def delta_tau_max(self) -> np.ndarray:
        """The rate limits (N·m per cycle)."""
        return self._step_upper.copy()

    @property
    def last(self) -> np.ndarray:
        """The torque commanded at the last cycle (N·m)."""
        return self._last.copy()

    @property
    def kernel_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The limiter's own last torque (N·m), torque limits (N·m) and rate limits (N·m per
        cycle) arrays (not copies), for compiled kernels that limit in place."""
        return self._last, self._upper, self._step_upper

    def reset(self, tau: np.ndarray) -> None:
        """Take ``tau`` (N·m, saturated to the limits) as the torque of the previous cycle."""
        np.minimum(tau, self._upper, out=self._last)
        np.maximum(self._last, self._lower, out=self._last)

    def __call__(self, tau: np.ndarray) -> np.ndarray:
        """Limit the desired torque ``tau`` (N·m) and return the torque to command (a new array)."""
        np.subtract(tau, self._last, out=self._step)
        np.minimum(self._step, self._step_upper, out=self._step)
        np.maximum(self._step, self._step_lower, out=self._step)
        self._last += self._step
        np.minimum(self._last, self._upper, out=self._last)
        np.maximum(self._last, self._lower, out=self._last)
        return self._last.copy()
