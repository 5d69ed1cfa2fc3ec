"""Fitting Cartesian DMP weights to a demonstration by ridge regression.

Pipeline: check the samples, resample them onto a uniform time grid (linear interpolation; the
quaternions component-wise and renormalised, which is accurate for densely sampled motion),
low-pass filter them (by default; :func:`low_pass`), take finite differences, and solve for the
weights of all six dimensions at once.

The filter is a zero-phase Butterworth low-pass (``scipy.signal.butter`` + ``filtfilt``, order
2 run forward and backward: a 4th-order magnitude response, 0.5 (-6 dB) at the cut-off) with the
cut-off :data:`DEFAULT_CUTOFF_HZ` = 10 Hz unless the caller gives another one or ``None``. A
recorded demonstration carries sensor noise, and differentiating it twice amplifies white noise
by ``1 / dt²``: fitted unfiltered, 0.5 mm of white noise sampled at 1 kHz winds the forcing term
up so far that a 1 s DMP whose goal is moved 40 cm swings about 0.1 m away from it at 1.5 τ and
is still about 10 mm off at 2 τ; filtered at 10 Hz it is within 1 mm at 2 τ
(``tests/skills/dmp/test_cartesian.py``). Human arm motion lies below a few hertz, so the filter
leaves a smooth demonstration nearly as it is, but not exactly: a fit that must reproduce its
samples to rounding error (a trajectory the DMP can represent) passes ``cutoff_hz=None``.

The finite differences are the exact inverse of the integrator's semi-implicit Euler step
(backward differences for velocities, forward differences of those for accelerations, see
:func:`skills.dmp.position.inputs_from_motion`), not central differences (``np.gradient``):
central differences disagree with the integrator by O(h²) and a trajectory that the DMP can
represent would come back with errors of that size instead of to rounding error.

The weights minimise, for every dimension ``d``, ``mean_k (Φ[k] · w_d - f_d[k])² + λ |w_d|²``
over the forcing targets ``f`` (one regularised least-squares problem, six right-hand sides).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import LinAlgError, solve
from scipy.signal import butter, filtfilt

from skills import spatial as quat
from skills.dmp.canonical import (
    CanonicalSystem,
    DMPError,
    PhaseBasis,
    check_array,
    check_positive,
    check_unit_quaternions,
)
from skills.dmp.orientation import angular_velocities, orientation_error
from skills.dmp.position import (
    Formulation,
    Gains,
    forcing_offset,
    forcing_scale,
    inputs_from_motion,
)

FloatArray = NDArray[np.float64]

MIN_SAMPLES = 3
"""Fewest samples a fit accepts: second differences need three."""

DEFAULT_CUTOFF_HZ = 10.0
"""Cut-off (Hz) of the fit's default zero-phase Butterworth low-pass (see the module docstring)."""

DEFAULT_FILTER_ORDER = 2
"""Butterworth order of that filter (run forward and backward: the magnitude response squared)."""

DEFAULT_REGULARISATION = 1e-12
"""Ridge coefficient ``λ`` (units of the weights squared, relative to the mean squared target)."""

MIN_DISPLACEMENT = 1e-6
"""Smallest demonstrated ``|g - y₀|`` (m or rad) per dimension that ``IJSPEERT2013`` divides by."""


@dataclass(frozen=True)
class UniformSamples:
    """A demonstration on a uniform time grid.

    Attributes:
        dt: sampling step (s).
        position: positions (N, 3), m, world frame.
        quaternion: sign-continuous unit quaternions (N, 4), w-x-y-z, world frame.
    """

    dt: float
    position: FloatArray
    quaternion: FloatArray

    @property
    def duration(self) -> float:
        """Time from the first to the last sample (s)."""
        return self.dt * (len(self.position) - 1)


def check_samples(
    t: ArrayLike, position: ArrayLike, quaternion: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Validate demonstration samples and return them as float arrays.

    Raises:
        DMPError: on wrong shapes, non-finite values, fewer than :data:`MIN_SAMPLES` samples,
            time that does not increase strictly, or quaternions that are not unit.
    """
    t = check_array("t", t, (-1,), "s")
    n = len(t)
    if n < MIN_SAMPLES:
        raise DMPError(f"a fit needs at least {MIN_SAMPLES} samples, got {n}")
    position = check_array("position", position, (n, 3), "m")
    quaternion = check_array("quaternion", quaternion, (n, 4), "w, x, y, z")
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        k = int(np.argmax(steps <= 0.0))
        raise DMPError(
            f"t must increase strictly (s); t[{k + 1}] = {float(t[k + 1])!r} follows "
            f"t[{k}] = {float(t[k])!r}"
        )
    check_unit_quaternions("quaternion", quaternion)
    return t, position, quat.make_continuous(quaternion)


def resample(
    t: FloatArray, position: FloatArray, quaternion: FloatArray, dt: float | None = None
) -> UniformSamples:
    """Interpolate checked samples onto a uniform grid from ``t[0]`` to ``t[-1]``.

    Args:
        t: strictly increasing times (N,), s.
        position: positions (N, 3), m.
        quaternion: sign-continuous unit quaternions (N, 4).
        dt: wanted step (s); the grid uses the nearest step that divides the duration.
            ``None`` keeps the number of samples.

    Returns:
        The uniform samples.
    """
    duration = float(t[-1] - t[0])
    if dt is None:
        intervals = len(t) - 1
    else:
        intervals = max(MIN_SAMPLES - 1, round(duration / check_positive("dt", dt, "s")))
    grid = t[0] + duration * np.arange(intervals + 1) / intervals
    positions = np.stack([np.interp(grid, t, column) for column in position.T], axis=1)
    components = np.stack([np.interp(grid, t, column) for column in quaternion.T], axis=1)
    return UniformSamples(duration / intervals, positions, quat.normalise(components))


def low_pass(
    samples: UniformSamples, cutoff_hz: float, order: int = DEFAULT_FILTER_ORDER
) -> UniformSamples:
    """Zero-phase Butterworth low-pass filter of positions and quaternion components.

    ``filtfilt`` runs the filter forward and backward (no phase lag, magnitude response
    ``1 / (1 + (f / f_c)^(2 order))``), with odd extensions of ``3 × (order + 1)`` samples at
    both ends, so the first and last positions stay where they were recorded up to the
    filtered noise.

    Args:
        samples: uniform samples.
        cutoff_hz: cut-off frequency ``f_c`` (Hz), below the Nyquist frequency ``1 / (2 dt)``.
        order: Butterworth order (an integer >= 1; the zero-phase filter doubles it).

    Raises:
        DMPError: for a cut-off outside (0, Nyquist), an order that is not an integer >= 1,
            or too few samples to pad the filter.
    """
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or order < 1:
        raise DMPError(f"filter_order must be an integer >= 1, got {order!r}")
    nyquist = 0.5 / samples.dt
    cutoff = check_positive("cutoff_hz", cutoff_hz, "Hz")
    if cutoff >= nyquist:
        raise DMPError(
            f"cutoff_hz must lie below the Nyquist frequency {nyquist:g} Hz of the "
            f"{samples.dt:g} s sampling grid, got {cutoff}; pass cutoff_hz=None to fit "
            "unfiltered"
        )
    b, a = butter(order, cutoff / nyquist)
    padding = 3 * max(len(a), len(b))
    if len(samples.position) <= padding:
        raise DMPError(
            f"low-pass filtering of order {order} needs more than {padding} samples, "
            f"got {len(samples.position)}; pass cutoff_hz=None to fit unfiltered"
        )
    position = filtfilt(b, a, samples.position, axis=0)
    quaternion = quat.make_continuous(quat.normalise(filtfilt(b, a, samples.quaternion, axis=0)))
    return UniformSamples(samples.dt, position, quaternion)


def hold_at_end(samples: UniformSamples, seconds: float) -> UniformSamples:
    """The samples followed by ``seconds`` (s, >= 0) of the last pose at rest.

    A DMP reproduces the demonstration's end state, velocity included; a demonstration that
    ends with the hand still moving (an operator's tremor) leaves a forcing term that is still
    pushing when the phase runs out, and a long DMP, whose attractor is slow (its time constant
    scales with ``τ``), then drifts far from its goal after ``τ``. Fitting to a demonstration
    that ends at rest removes that push.
    """
    seconds = float(seconds)
    if not np.isfinite(seconds) or seconds < 0.0:
        raise DMPError(f"end_hold must be a finite number >= 0 s, got {seconds!r}")
    n = round(seconds / samples.dt)
    if n == 0:
        return samples
    position = np.concatenate([samples.position, np.repeat(samples.position[-1:], n, axis=0)])
    quaternion = np.concatenate([samples.quaternion, np.repeat(samples.quaternion[-1:], n, axis=0)])
    return UniformSamples(samples.dt, position, quaternion)


def ridge(design: FloatArray, targets: FloatArray, regularisation: float) -> FloatArray:
    """Ridge regression for all target columns at once.

    Solves ``min_W mean_k |design[k] W - targets[k]|² + λ |W|²`` through its normal equations
    ``(ΦᵀΦ / M + λ I) W = Φᵀ F / M`` with a Cholesky factorisation of the small (n, n) matrix.
    The basis is well conditioned (cond(Φ) ≈ 300 for 15 functions), and unlike an SVD-based
    ``lstsq`` this stays fast when the BLAS threads compete for busy cores.

    Args:
        design: design matrix Φ (M, n).
        targets: targets F (M, d).
        regularisation: ``λ`` >= 0.

    Returns:
        Weights (d, n).

    Raises:
        DMPError: if ``λ = 0`` and the design matrix is rank deficient.
    """
    m, n = design.shape
    gram = design.T @ design / m + regularisation * np.eye(n)
    try:
        weights = solve(gram, design.T @ targets / m, assume_a="pos", check_finite=False)
    except LinAlgError as exc:
        raise DMPError(
            f"the {m} x {n} design matrix is rank deficient; use regularisation > 0 or fewer "
            "basis functions"
        ) from exc
    return weights.T


def fit_weights(
    samples: UniformSamples,
    basis: PhaseBasis,
    canonical: CanonicalSystem,
    gains: Gains,
    formulation: Formulation,
    goal_position: FloatArray,
    goal_quaternion: FloatArray,
    regularisation: float = DEFAULT_REGULARISATION,
) -> FloatArray:
    """Weights (6, n_basis) that reproduce ``samples`` from rest with ``τ = samples.duration``.

    Rows are ordered x, y, z (position, m) then the three rotation-vector components (rad).

    Raises:
        DMPError: for a negative ``regularisation``, or for ``IJSPEERT2013`` when a dimension
            does not move (``|g - y₀| <`` :data:`MIN_DISPLACEMENT`).
    """
    if not regularisation >= 0.0:
        raise DMPError(f"regularisation must be >= 0, got {regularisation!r}")
    dt, tau = samples.dt, samples.duration
    n = len(samples.position)
    error = np.hstack(
        (goal_position - samples.position, orientation_error(goal_quaternion, samples.quaternion))
    )
    velocity = np.hstack(
        (
            np.vstack((np.zeros((1, 3)), np.diff(samples.position, axis=0) / dt)),
            angular_velocities(samples.quaternion, dt),
        )
    )
    start_error = error[0]
    if formulation is Formulation.IJSPEERT2013 and np.any(np.abs(start_error) < MIN_DISPLACEMENT):
        d = int(np.argmin(np.abs(start_error)))
        raise DMPError(
            f"formulation {formulation.value!r} scales the forcing term by the demonstrated "
            f"displacement g - y0, which is {start_error[d]:.3g} in dimension {d} (x, y, z, rx, "
            f"ry, rz); it needs |g - y0| >= {MIN_DISPLACEMENT:g} in every dimension. "
            f"Use formulation {Formulation.HOFFMANN2009.value!r}"
        )
    phase = canonical.phase(dt * np.arange(n - 1), tau)
    inputs = inputs_from_motion(gains, tau, dt, error, velocity)
    offset = forcing_offset(formulation, gains, start_error)
    targets = (inputs + offset * phase[:, None]) / forcing_scale(formulation, gains, start_error)
    return ridge(basis(phase), targets, regularisation)
