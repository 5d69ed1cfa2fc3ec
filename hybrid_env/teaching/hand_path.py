"""The operator's hand path: minimum-jerk segments through waypoints, with human noise.

The path is made of minimum-jerk segments (:func:`skills.spatial.minimum_jerk`, attitudes by
:func:`skills.spatial.slerp`) through :class:`Waypoint` poses, with random hesitations, slight
overshoot and correction, speed-dependent wander and 8-12 Hz physiological tremor
(:data:`~hybrid_env.teaching.human.TREMOR_BAND`), all drawn from a seeded
``numpy.random.Generator`` (:func:`plan_hand_path`). It is sampled at the physics timestep as a
:class:`HandPath`, which :class:`~hybrid_env.teaching.hand.SimulatedHand` pulls the TCP toward.

Frames and units: world frame; metres, radians, seconds; quaternions (w, x, y, z).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.signal import butter, sosfiltfilt

from hybrid_env.robot import GRIPPER_CLOSED
from hybrid_env.teaching.errors import HumanModelError
from hybrid_env.teaching.human import (
    TREMOR_BAND,
    WANDER_CUTOFF,
    HumanStyle,
    check_positive,
)
from skills import spatial as quat
from skills.dmp import orientation
from skills.spatial import FloatArray, minimum_jerk, slerp


@dataclass(frozen=True)
class Waypoint:
    """A TCP pose the operator guides the arm to, and what they do there.

    Attributes:
        position: TCP position (3,), m, world frame.
        quaternion: TCP attitude (4,), unit, w-x-y-z, world frame.
        gripper: gripper command given on arrival (1 open, 0 closed); None leaves it.
        dwell: time (s) the hand holds still after arriving (and after the gripper command).
        style: how the operator moves on the way here; None: the path's style (an operator
            slows down for a precise approach, Fitts' law).

    Raises:
        HumanModelError: a non-finite pose, a non-unit quaternion, or a negative dwell.
    """

    position: FloatArray
    quaternion: FloatArray
    gripper: float | None = None
    dwell: float = 0.0
    style: HumanStyle | None = None

    def __post_init__(self) -> None:
        position = np.array(self.position, dtype=float)
        attitude = np.array(self.quaternion, dtype=float)
        if position.shape != (3,) or not np.all(np.isfinite(position)):
            raise HumanModelError(f"waypoint position must be 3 finite numbers (m), got {position}")
        if attitude.shape != (4,) or abs(float(np.linalg.norm(attitude)) - 1.0) > 1e-6:
            raise HumanModelError(
                f"waypoint quaternion must be a unit quaternion (w, x, y, z), got {attitude}"
            )
        if self.gripper is not None and not 0.0 <= float(self.gripper) <= 1.0:
            raise HumanModelError(f"waypoint gripper must be in [0, 1], got {self.gripper!r}")
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "quaternion", attitude)
        dwell = check_positive("dwell", self.dwell, "s", allow_zero=True)
        object.__setattr__(self, "dwell", dwell)


@dataclass(frozen=True)
class HandPath:
    """Where the operator's hand is at every physics step.

    Attributes:
        dt: sampling step (s), the physics timestep.
        position: hand positions (N, 3), m, world frame.
        quaternion: hand attitudes (N, 4), w-x-y-z, world frame, sign-continuous.
        velocity: hand velocities (N, 3), m/s, world frame.
        angular_velocity: hand angular velocities (N, 3), rad/s, world frame.
        gripper: gripper command (N,) the operator gives (1 open, 0 closed).
        clean_position: the positions (N, 3) without wander and tremor (m), for reference.
    """

    dt: float
    position: FloatArray
    quaternion: FloatArray
    velocity: FloatArray
    angular_velocity: FloatArray
    gripper: FloatArray
    clean_position: FloatArray

    def __len__(self) -> int:
        return len(self.position)

    @property
    def duration(self) -> float:
        """Time from the first to the last sample (s)."""
        return self.dt * (len(self.position) - 1)


@dataclass(frozen=True)
class _Piece:
    """One minimum-jerk piece of the clean hand path (a hold when start equals end)."""

    duration: float
    start_position: FloatArray
    end_position: FloatArray
    start_quaternion: FloatArray
    end_quaternion: FloatArray
    gripper: float
    style: HumanStyle


def _band_noise(
    rng: np.random.Generator, n: int, fs: float, band: tuple[float, float] | float, scale: float
) -> FloatArray:
    """Gaussian noise (n, 3), band-limited (zero-phase Butterworth) and scaled to the standard
    deviation ``scale`` per axis; ``band`` is (low, high) Hz for band-pass, one number for
    low-pass."""
    if scale == 0.0:
        return np.zeros((n, 3))
    if isinstance(band, tuple):
        sos = butter(2, band, btype="bandpass", fs=fs, output="sos")
    else:
        sos = butter(2, band, btype="lowpass", fs=fs, output="sos")
    white = rng.standard_normal((n + 2000, 3))
    filtered = sosfiltfilt(sos, white, axis=0)[1000 : 1000 + n]
    return scale * filtered / filtered.std(axis=0)


def _segment_duration(
    style: HumanStyle, rng: np.random.Generator, length: float, angle: float
) -> float:
    nominal = max(1.875 * length / style.peak_speed, 1.875 * angle / style.peak_angular_speed)
    jitter = max(0.5, 1.0 + style.duration_jitter * float(rng.standard_normal()))
    return max(style.min_segment_duration, nominal * jitter)


def _hesitation(style: HumanStyle, rng: np.random.Generator) -> float:
    """Length (s) of a pause if the operator hesitates now, else 0."""
    if rng.random() >= style.hesitation_probability:
        return 0.0
    return float(rng.uniform(*style.hesitation_duration))


def _miss(
    style: HumanStyle, rng: np.random.Generator, start: FloatArray, end: FloatArray
) -> FloatArray:
    """Where the hand arrives instead of ``end`` (m): past it along the motion, and sideways."""
    step = end - start
    length = float(np.linalg.norm(step))
    if length < 1e-4:
        return end.copy()
    direction = step / length
    along = max(0.0, style.overshoot + style.overshoot_spread * float(rng.standard_normal()))
    sideways = style.overshoot_spread * rng.standard_normal(3)
    sideways -= direction * float(sideways @ direction)
    return end + length * (along * direction + sideways)


def _plan_pieces(
    start_position: FloatArray,
    start_quaternion: FloatArray,
    waypoints: Sequence[Waypoint],
    style: HumanStyle,
    rng: np.random.Generator,
    gripper: float,
) -> list[_Piece]:
    pieces: list[_Piece] = []
    position, attitude = start_position, start_quaternion
    current = style

    def move(to_position: FloatArray, to_quaternion: FloatArray, duration: float) -> None:
        nonlocal position, attitude
        if duration > 0.0:
            pieces.append(
                _Piece(duration, position, to_position, attitude, to_quaternion, gripper, current)
            )
        position, attitude = to_position, to_quaternion

    def hold(duration: float) -> None:
        move(position, attitude, duration)

    hold(float(rng.uniform(*style.hesitation_duration)))
    for waypoint in waypoints:
        current = style if waypoint.style is None else waypoint.style
        length = float(np.linalg.norm(waypoint.position - position))
        angle = float(quat.angle_between(waypoint.quaternion, attitude))
        if length > 1e-4 or angle > 1e-4:
            hold(_hesitation(current, rng))
            aim = _miss(current, rng, position, waypoint.position)
            duration = _segment_duration(current, rng, length, angle)
            pause = _hesitation(current, rng)
            if pause > 0.0:
                split = float(rng.uniform(0.35, 0.65))
                middle = slerp(attitude, waypoint.quaternion, np.array([split]))[0]
                move(position + split * (aim - position), middle, split * duration)
                hold(pause)
                duration *= 1.0 - split
            move(aim, waypoint.quaternion, duration)
            if float(np.linalg.norm(aim - waypoint.position)) > 1e-4:
                move(waypoint.position, waypoint.quaternion, current.correction_duration)
        if waypoint.gripper is not None:
            gripper = float(waypoint.gripper)
        hold(waypoint.dwell)
    return pieces


def plan_hand_path(
    start_position: ArrayLike,
    start_quaternion: ArrayLike,
    waypoints: Sequence[Waypoint],
    style: HumanStyle,
    rng: np.random.Generator,
    *,
    dt: float = 0.001,
    gripper: float = GRIPPER_CLOSED,
) -> HandPath:
    """A human-like hand path from a start pose through ``waypoints``.

    The clean path is a sequence of minimum-jerk segments (position linear in
    :func:`minimum_jerk`, attitude by :func:`slerp` on the same profile): a short pause first;
    before a segment and again halfway through it the operator hesitates with
    ``style.hesitation_probability``; each segment aims slightly past and beside its waypoint
    (``style.overshoot``, ``style.overshoot_spread``) and a short correction brings the hand
    back onto it; a gripper command is given on arrival and the hand then holds still for the
    waypoint's dwell; a last hold lets the arm settle. On top come the wander (low-pass noise,
    scaled by the clean path's speed relative to ``style.peak_speed``) and the tremor
    (band-pass noise in :data:`TREMOR_BAND`) in position and attitude.

    Args:
        start_position: where the hand takes hold of the TCP (3,), m, world frame.
        start_quaternion: the TCP attitude there (4,), w-x-y-z.
        waypoints: the poses to visit, in order.
        style: how the operator moves.
        rng: the source of every random choice (seed it for a reproducible demonstration).
        dt: sampling step (s), the physics timestep.
        gripper: the gripper command at the start (1 open, 0 closed).

    Returns:
        The hand path sampled every ``dt``.

    Raises:
        HumanModelError: an invalid start pose, step or gripper command.
    """
    start = Waypoint(np.asarray(start_position), np.asarray(start_quaternion), gripper)
    dt = check_positive("dt", dt, "s")
    pieces = _plan_pieces(start.position, start.quaternion, waypoints, style, rng, float(gripper))
    ends = np.cumsum([piece.duration for piece in pieces])
    n = round(float(ends[-1]) / dt) + 1
    times = dt * np.arange(n)
    index = np.minimum(np.searchsorted(ends, times, side="right"), len(pieces) - 1)
    begins = ends - np.array([piece.duration for piece in pieces])
    clean = np.empty((n, 3))
    attitude = np.empty((n, 4))
    command = np.empty(n)
    wander_gain = np.empty(n)
    for k, piece in enumerate(pieces):
        mask = index == k
        s = minimum_jerk((times[mask] - begins[k]) / piece.duration)
        step = piece.end_position - piece.start_position
        clean[mask] = piece.start_position + s[:, None] * step
        attitude[mask] = slerp(piece.start_quaternion, piece.end_quaternion, s)
        command[mask] = piece.gripper
        wander_gain[mask] = piece.style.wander / piece.style.peak_speed
    speed = np.linalg.norm(np.gradient(clean, dt, axis=0), axis=1)
    fs = 1.0 / dt
    wander = _band_noise(rng, n, fs, WANDER_CUTOFF, 1.0) * (wander_gain * speed)[:, None]
    position = clean + wander + _band_noise(rng, n, fs, TREMOR_BAND, style.tremor)
    shake = _band_noise(rng, n, fs, TREMOR_BAND, style.rotational_tremor)
    attitude = quat.make_continuous(quat.multiply(quat.from_rotation_vector(shake), attitude))
    return HandPath(
        dt=dt,
        position=position,
        quaternion=attitude,
        velocity=np.gradient(position, dt, axis=0),
        angular_velocity=orientation.angular_velocities(attitude, dt),
        gripper=command,
        clean_position=clean,
    )
