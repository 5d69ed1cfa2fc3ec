"""Cartesian DMP: a position DMP and a unit-quaternion orientation DMP over one phase.

The end-effector pose is a position ``p`` (m, world frame) and an attitude ``q`` (unit quaternion,
w-x-y-z, world frame). Both follow the transformation system of :mod:`skills.dmp.position`,
driven by one canonical system (:mod:`skills.dmp.canonical`); the orientation error is the
rotation vector ``2 log(g ⊗ q̄)`` (:mod:`skills.dmp.orientation`, Ude et al. 2014).

Parameter layout (shared by the numpy integrator here and the torch one in
:mod:`skills.dmp.batch`): ``weights`` has shape (6, n_basis), rows x, y, z, rx, ry, rz; the flat
vector for policy search is ``weights.ravel()`` (row-major). With the default
``Formulation.HOFFMANN2009`` the weights are in metres (rows 0-2) and radians (rows 3-5).

Execution:

- :meth:`CartesianDMP.rollout` integrates open loop and returns sampled poses.
- :meth:`CartesianDMP.begin` and :meth:`CartesianDMP.step` run it online: each step takes the
  measured pose, slows the phase when the robot lags the reference (phase stopping,
  ``τ_eff = τ (1 + k_p |p_actual - p_ref| + k_o ∠(q_actual, q_ref))``) and returns the next
  reference pose and velocities. A goal change at run time is ``state.with_goal(...)``.

Both use the same semi-implicit Euler step; for a constant ``τ`` they agree to rounding error.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from skills import spatial as quat
from skills.dmp import orientation
from skills.dmp import position as transformation
from skills.dmp.canonical import (
    DEFAULT_ALPHA_X,
    DEFAULT_OVERLAP,
    CanonicalSystem,
    DMPError,
    PhaseBasis,
    check_array,
    check_positive,
    check_unit_quaternions,
)
from skills.dmp.fit import (
    DEFAULT_REGULARISATION,
    check_samples,
    fit_weights,
    hold_at_end,
    low_pass,
    resample,
)
from skills.dmp.position import DEFAULT_ALPHA, Formulation, Gains
from skills.errors import FileFormatError
from skills.fileio import check_version, read_header, read_npz, require_field, write_npz

FloatArray = NDArray[np.float64]

FILE_KIND = "cartesian_dmp"
FILE_VERSION = 1
UNITS = {"position": "m", "time": "s"}
FRAME = "world"
QUATERNION_ORDER = "wxyz"
N_DIMS = 6
"""Dimensions of the forcing term: x, y, z (m) and the rotation vector rx, ry, rz (rad)."""


def _position(name: str, value: ArrayLike) -> FloatArray:
    return check_array(name, value, (3,), "m, world frame")


def _quaternion(name: str, value: ArrayLike) -> FloatArray:
    array = check_array(name, value, (4,), "w, x, y, z")
    check_unit_quaternions(name, array)
    return quat.normalise(array)


def _weight_array(value: ArrayLike) -> FloatArray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DMPError(f"weights must be numeric, got {type(value).__name__}") from exc


def _as_tuple(q: FloatArray) -> quat.QuaternionTuple:
    w, x, y, z = q.tolist()
    return w, x, y, z


def _pose_error(
    goal_position: FloatArray,
    goal_quaternion: FloatArray,
    position: FloatArray,
    quaternion: FloatArray,
) -> FloatArray:
    """The 6-D error ``(g_p - p, 2 log(g_q ⊗ q̄))`` (m, rad) from a pose to a goal pose."""
    return np.concatenate(
        (goal_position - position, orientation.orientation_error(goal_quaternion, quaternion))
    )


def _formulation(value: Formulation | str) -> Formulation:
    try:
        return Formulation(value)
    except ValueError as exc:
        accepted = ", ".join(repr(f.value) for f in Formulation)
        raise DMPError(f"formulation must be one of {accepted}, got {value!r}") from exc


@dataclass(frozen=True)
class CartesianDMPState:
    """State of an online Cartesian DMP run (see :meth:`CartesianDMP.step`).

    Attributes:
        time: time since :meth:`CartesianDMP.begin` (s).
        phase: phase ``x`` of the canonical system (1 at the start, decaying to 0).
        position: reference position (3,), m, world frame.
        velocity: reference linear velocity (3,), m/s, world frame.
        quaternion: reference attitude (4,), unit, w-x-y-z, world frame.
        angular_velocity: reference angular velocity (3,), rad/s, world frame.
        start_position: where the run started (3,), m.
        start_quaternion: attitude where the run started (4,).
        goal_position: goal position (3,), m.
        goal_quaternion: goal attitude (4,).
        tau: temporal scaling ``τ`` (s), the duration of the unperturbed movement.
        position_error_gain: phase-stopping gain ``k_p`` (1/m), 0 disables it.
        orientation_error_gain: phase-stopping gain ``k_o`` (1/rad), 0 disables it.
    """

    time: float
    phase: float
    position: FloatArray
    velocity: FloatArray
    quaternion: FloatArray
    angular_velocity: FloatArray
    start_position: FloatArray
    start_quaternion: FloatArray
    goal_position: FloatArray
    goal_quaternion: FloatArray
    tau: float
    position_error_gain: float = 0.0
    orientation_error_gain: float = 0.0

    def with_goal(
        self, position: ArrayLike | None = None, quaternion: ArrayLike | None = None
    ) -> CartesianDMPState:
        """The same run with a new goal position (m) and/or attitude (w-x-y-z); None keeps it."""
        return replace(
            self,
            goal_position=self.goal_position
            if position is None
            else _position("goal_position", position),
            goal_quaternion=(
                self.goal_quaternion
                if quaternion is None
                else _quaternion("goal_quaternion", quaternion)
            ),
        )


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
        flat = _weight_array(weights)
        if flat.ndim == 2:
            n_basis = flat.shape[1]
        elif flat.ndim == 1 and flat.size % N_DIMS == 0:
            n_basis = flat.size // N_DIMS
        else:
            raise DMPError(
                f"weights must have shape (6, n_basis) or (6 n_basis,), got {flat.shape}"
            )
        self._basis = PhaseBasis(n_basis, self._canonical.alpha_x, basis_overlap)
        self._formulation = _formulation(formulation)
        self._tau = check_positive("tau", tau, "s")
        self._start_position = _position("start_position", start_position)
        self._start_quaternion = _quaternion("start_quaternion", start_quaternion)
        self._goal_position = _position("goal_position", goal_position)
        self._goal_quaternion = _quaternion("goal_quaternion", goal_quaternion)
        self.weights = weights

    @classmethod
    def fit(
        cls,
        t: ArrayLike,
        position: ArrayLike,
        quaternion: ArrayLike,
        n_basis: int = 15,
        *,
        dt: float | None = None,
        cutoff_hz: float | None = None,
        filter_order: int = 2,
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
            cutoff_hz: low-pass cut-off (Hz) applied after resampling; None does not filter.
            filter_order: Butterworth order of that filter.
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
            else _position("goal_position", goal_position)
        )
        goal_q = (
            samples.quaternion[-1]
            if goal_quaternion is None
            else _quaternion("goal_quaternion", goal_quaternion)
        )
        alpha = check_positive("alpha", alpha)
        gains = Gains(alpha, alpha / 4.0 if beta is None else beta)
        canonical = CanonicalSystem(alpha_x)
        formulation = _formulation(formulation)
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

    @property
    def weights(self) -> FloatArray:
        """Forcing-term weights (6, n_basis), rows x, y, z, rx, ry, rz (a copy)."""
        return self._weights.copy()

    @weights.setter
    def weights(self, value: ArrayLike) -> None:
        array = _weight_array(value)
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
            pick(start_position, self._start_position, _position, "start_position"),
            pick(start_quaternion, self._start_quaternion, _quaternion, "start_quaternion"),
            pick(goal_position, self._goal_position, _position, "goal_position"),
            pick(goal_quaternion, self._goal_quaternion, _quaternion, "goal_quaternion"),
            self._tau if tau is None else check_positive("tau", tau, "s"),
        )

    def _forcing_inputs(
        self, forcing: FloatArray, phase: FloatArray | float, start_error: FloatArray
    ) -> FloatArray:
        """Forcing inputs ``u = s ⊙ f - o x`` (see :class:`Formulation`), broadcasting."""
        scale = transformation.forcing_scale(self._formulation, self._gains, start_error)
        offset = transformation.forcing_offset(self._formulation, self._gains, start_error)
        return scale * forcing - offset * phase

    def rollout(
        self,
        dt: float,
        start_position: ArrayLike | None = None,
        start_quaternion: ArrayLike | None = None,
        goal_position: ArrayLike | None = None,
        goal_quaternion: ArrayLike | None = None,
        tau: float | None = None,
        duration: float | None = None,
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Integrate open loop from rest with steps of ``dt``.

        Args:
            dt: integration and sampling step (s).
            start_position: start position (3,), m; None: the demonstrated start.
            start_quaternion: start attitude (4,); None: the demonstrated start.
            goal_position: goal position (3,), m; None: the demonstrated goal.
            goal_quaternion: goal attitude (4,); None: the demonstrated goal.
            tau: temporal scaling (s); None: the demonstrated duration. ``2 τ`` runs the same
                path at half the speed.
            duration: how long to integrate (s); None: ``tau``. After a goal change allow
                about ``2 τ`` for the pose to settle within a millimetre.

        Returns:
            ``(times (T,), positions (T, 3), quaternions (T, 4))`` with ``T = round(duration /
            dt) + 1`` samples from ``t = 0``.
        """
        dt = check_positive("dt", dt, "s")
        start_p, start_q, goal_p, goal_q, tau = self._resolve(
            start_position, start_quaternion, goal_position, goal_quaternion, tau
        )
        duration = tau if duration is None else check_positive("duration", duration, "s")
        n_steps = max(1, round(duration / dt))
        times = dt * np.arange(n_steps + 1)
        phase = self._canonical.phase(times[:-1], tau)
        start_error = _pose_error(goal_p, goal_q, start_p, start_q)
        inputs = self._forcing_inputs(
            self._basis(phase) @ self._weights.T, phase[:, None], start_error
        )
        errors = transformation.integrate(self._gains, tau, dt, start_error[:3], inputs[:, :3])
        quaternions = orientation.integrate(self._gains, tau, dt, start_q, goal_q, inputs[:, 3:])
        return times, goal_p - errors, quaternions

    def begin(
        self,
        start_position: ArrayLike | None = None,
        start_quaternion: ArrayLike | None = None,
        goal_position: ArrayLike | None = None,
        goal_quaternion: ArrayLike | None = None,
        tau: float | None = None,
        *,
        position_error_gain: float = 0.0,
        orientation_error_gain: float = 0.0,
    ) -> CartesianDMPState:
        """Start an online run at rest (see :meth:`step`).

        Args:
            start_position: start position (3,), m, typically the measured TCP position;
                None: the demonstrated start.
            start_quaternion: start attitude (4,), typically the measured TCP attitude.
            goal_position: goal position (3,), m; None: the demonstrated goal.
            goal_quaternion: goal attitude (4,); None: the demonstrated goal (the learnt one
                when perception gives a position only).
            tau: temporal scaling (s); None: the demonstrated duration.
            position_error_gain: phase-stopping gain ``k_p`` (1/m) >= 0.
            orientation_error_gain: phase-stopping gain ``k_o`` (1/rad) >= 0.

        Returns:
            The state at ``t = 0``.
        """
        start_p, start_q, goal_p, goal_q, tau = self._resolve(
            start_position, start_quaternion, goal_position, goal_quaternion, tau
        )
        gains = {
            "position_error_gain": position_error_gain,
            "orientation_error_gain": orientation_error_gain,
        }
        for name, value in gains.items():
            if not 0.0 <= float(value) < np.inf:
                raise DMPError(f"{name} must be a finite number >= 0, got {value!r}")
        return CartesianDMPState(
            time=0.0,
            phase=1.0,
            position=start_p.copy(),
            velocity=np.zeros(3),
            quaternion=start_q.copy(),
            angular_velocity=np.zeros(3),
            start_position=start_p,
            start_quaternion=start_q,
            goal_position=goal_p,
            goal_quaternion=goal_q,
            tau=tau,
            position_error_gain=float(position_error_gain),
            orientation_error_gain=float(orientation_error_gain),
        )

    def step(
        self,
        state: CartesianDMPState,
        dt: float,
        actual_position: ArrayLike | None = None,
        actual_quaternion: ArrayLike | None = None,
    ) -> CartesianDMPState:
        """Advance an online run by one semi-implicit Euler step of ``dt``.

        With phase stopping enabled in :meth:`begin`, the measured pose slows the whole system
        for this step: ``τ_eff = τ (1 + k_p |p_actual - p_ref| + k_o ∠(q_actual, q_ref))``.

        Args:
            state: the current state (from :meth:`begin` or the previous step).
            dt: step (s), e.g. 0.001 at 1 kHz.
            actual_position: measured position (3,), m; None: no position feedback.
            actual_quaternion: measured attitude (4,); None: no orientation feedback.

        Returns:
            The next state: reference pose and velocities at ``state.time + dt``.
        """
        dt = check_positive("dt", dt, "s")
        reference = _as_tuple(state.quaternion)
        goal = _as_tuple(state.goal_quaternion)
        slowdown = 1.0
        if actual_position is not None and state.position_error_gain > 0.0:
            lag = np.linalg.norm(_position("actual_position", actual_position) - state.position)
            slowdown += state.position_error_gain * float(lag)
        if actual_quaternion is not None and state.orientation_error_gain > 0.0:
            actual = _as_tuple(_quaternion("actual_quaternion", actual_quaternion))
            lag_rotation = quat.rotation_vector_tuple(
                quat.multiply_tuple(actual, quat.conjugate_tuple(reference))
            )
            slowdown += state.orientation_error_gain * math.hypot(*lag_rotation)
        tau = state.tau * slowdown
        start_rotation = quat.rotation_vector_tuple(
            quat.multiply_tuple(goal, quat.conjugate_tuple(_as_tuple(state.start_quaternion)))
        )
        rotation = quat.rotation_vector_tuple(
            quat.multiply_tuple(goal, quat.conjugate_tuple(reference))
        )
        start_error = np.array([*(state.goal_position - state.start_position), *start_rotation])
        error = np.array([*(state.goal_position - state.position), *rotation])
        inputs = self._forcing_inputs(
            self._weights @ self._basis(state.phase), state.phase, start_error
        )
        velocity = np.concatenate((state.velocity, state.angular_velocity))
        velocity = velocity + dt * transformation.acceleration(
            self._gains, tau, error, velocity, inputs
        )
        wx, wy, wz = (0.5 * dt * velocity[3:]).tolist()
        attitude = quat.multiply_tuple(quat.exp_tuple((wx, wy, wz)), reference)
        return replace(
            state,
            time=state.time + dt,
            phase=state.phase * self._canonical.decay(dt, tau),
            position=state.position + dt * velocity[:3],
            velocity=velocity[:3],
            quaternion=np.array(attitude) / math.hypot(*attitude),
            angular_velocity=velocity[3:],
        )

    def header(self) -> dict[str, Any]:
        """The JSON header stored in the npz file."""
        return {
            "kind": FILE_KIND,
            "version": FILE_VERSION,
            "n_basis": self.n_basis,
            "alpha": self.alpha,
            "beta": self.beta,
            "alpha_x": self.alpha_x,
            "tau": self.tau,
            "formulation": self.formulation.value,
            "basis_overlap": self.basis_overlap,
            "units": dict(UNITS),
            "frame": FRAME,
            "quaternion_order": QUATERNION_ORDER,
        }

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the DMP atomically as npz: arrays plus the JSON header in the array ``header``."""
        arrays = {
            "weights": self._weights,
            "start_position": self._start_position,
            "start_quaternion": self._start_quaternion,
            "goal_position": self._goal_position,
            "goal_quaternion": self._goal_quaternion,
        }
        write_npz(path, self.header(), arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> CartesianDMP:
        """Read a file written by :meth:`save`, validating every field.

        Raises:
            FileFormatError: for a corrupt or foreign file, naming the file, the field and the
                expected value.
        """
        arrays = read_npz(path, FILE_KIND)
        header = read_header(arrays, path)
        check_version(header, path, FILE_VERSION, FILE_KIND)
        n_basis = _header_field(
            header, "n_basis", path, "an integer >= 1", lambda v: type(v) is int and v >= 1
        )
        numbers = {
            name: _header_field(header, name, path, "a number > 0", _is_positive)
            for name in ("alpha", "beta", "alpha_x", "tau")
        }
        overlap = _header_field(
            header,
            "basis_overlap",
            path,
            "a number in (0, 1)",
            lambda v: _is_number(v) and 0 < v < 1,
        )
        formulation = _header_field(
            header,
            "formulation",
            path,
            " or ".join(repr(f.value) for f in Formulation),
            lambda v: v in {f.value for f in Formulation},
        )
        _header_field(header, "units", path, repr(UNITS), lambda v: v == UNITS)
        _header_field(header, "frame", path, repr(FRAME), lambda v: v == FRAME)
        _header_field(
            header,
            "quaternion_order",
            path,
            repr(QUATERNION_ORDER),
            lambda v: v == QUATERNION_ORDER,
        )
        shapes = {
            "weights": (N_DIMS, n_basis),
            "start_position": (3,),
            "start_quaternion": (4,),
            "goal_position": (3,),
            "goal_quaternion": (4,),
        }
        for name, shape in shapes.items():
            if name not in arrays:
                raise FileFormatError(f"{path}: missing array {name!r} (expected shape {shape})")
            if arrays[name].shape != shape or arrays[name].dtype.kind != "f":
                raise FileFormatError(
                    f"{path}: array {name!r} has shape {arrays[name].shape} and dtype "
                    f"{arrays[name].dtype}, expected float of shape {shape}"
                )
        try:
            return cls(
                arrays["weights"],
                arrays["start_position"],
                arrays["start_quaternion"],
                arrays["goal_position"],
                arrays["goal_quaternion"],
                numbers["tau"],
                alpha=numbers["alpha"],
                beta=numbers["beta"],
                alpha_x=numbers["alpha_x"],
                formulation=formulation,
                basis_overlap=overlap,
            )
        except DMPError as exc:
            raise FileFormatError(f"{path}: {exc}") from exc


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and np.isfinite(value)


def _is_positive(value: Any) -> bool:
    return _is_number(value) and value > 0


def _header_field(
    header: Mapping[str, Any],
    name: str,
    path: str | os.PathLike[str],
    expected: str,
    accept: Callable[[Any], bool],
) -> Any:
    value = require_field(header, name, path, expected)
    if not accept(value):
        raise FileFormatError(f"{path}: field {name!r} is {value!r}, expected {expected}")
    return value
