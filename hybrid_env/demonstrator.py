"""Simulated kinesthetic teaching: the arm floats in gravity compensation and a hand guides it.

The published system learns its fine skills from kinesthetic demonstrations: the iiwa is put in
gravity-compensation mode and an operator pulls the end-effector along the motion while its pose
is recorded. Here the same happens in the simulator:

- The env's Cartesian impedance controller hands over (bumplessly, :meth:`ControlLoop.switch`)
  to :class:`~hybrid_env.control.GravityCompensation`, ``τ = g(q) + C(q, q̇) q̇ − d q̇``, with a
  little joint damping ``d``, and gets the arm back afterwards, holding it where it was left.
- Headless, a simulated person's hand (:class:`SimulatedHand`) grips the gripper at the TCP and
  pulls it with a spring-damper wrench toward a human-like path (:func:`plan_hand_path`),

  .. math::  F = K_t (p_h - p) + D_t (v_h - v), \\qquad
             τ = K_r \\, \\mathrm{rotvec}(q_h ⊗ \\bar q) + D_r (ω_h - ω),

  applied at the TCP point of the gripper body (``mj_applyFT`` into ``qfrc_applied``). The path
  is made of minimum-jerk segments through waypoints, with random hesitations, slight overshoot
  and correction, speed-dependent wander and 8-12 Hz physiological tremor, all drawn from a
  seeded ``numpy.random.Generator``. What is recorded is where the *arm* went: the arm's inertia
  and damping filter the hand, so the demonstration follows the hand within millimetres to a few
  centimetres without being identical to it (the 10 Hz tremor reaches the TCP attenuated).
- Interactively (:func:`teach_interactive`, needs a display), the MuJoCo viewer shows the arm in
  gravity compensation; the person drags it with the viewer's perturbation (double-click the
  gripper, then Ctrl + right mouse button). Keys: **F10** starts a recording, **F10** again stops
  it and writes the file; **F12** toggles the gripper (open / closed). Letters, digits, Enter,
  Space, Backspace, Tab, the arrows, Page Up, ``[``, ``]``, ``-``, ``=`` and F1-F7 are taken by the
  viewer (rendering flags, groups, panels, cameras) and F8/F9 by some of its versions.

Recorded per sample, at :data:`DEFAULT_SAMPLE_RATE` (100 Hz) or more: time (s), TCP position
(m, world), TCP quaternion (w, x, y, z, world), the seven joint positions (rad) and the gripper
command the operator gave (the gripper actuator's ``ctrl``: 1 open, 0 closed by the elastic
band), as a :class:`skills.demonstrations.Demonstration`.

The published experiments (thesis, Sec. III; Fig. 13 compares the last with the first):

- :func:`grasp_demonstration`: from the stored ``grasp`` configuration (TCP 10 cm above the
  feeder block's grasp) down to the grasp, the gripper open (opened before the recording starts);
  the operator closes it at the end.
- :func:`place_demonstration`: from the stored ``assembly`` configuration down to the placing
  pose, :data:`PLACE_CLEARANCE` above the slot (recorded without a block); the gripper opens
  at the end.
- :func:`assembly_demonstration`: the DMP-only strategy's single long demonstration from
  ``home`` over the feeder (gripper opens), down to the grasp (it closes on the block), up,
  around the robot to the assembly site and down to the placing pose (it opens), by an operator
  in an awkward position (:data:`AWKWARD`).

Frames and units: world frame; metres, radians, seconds, newtons; quaternions (w, x, y, z).
"""

from __future__ import annotations

import math
import os
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Protocol

import mujoco
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray
from scipy.signal import butter, sosfiltfilt

from hybrid_env.control import ControlLoop, GravityCompensation
from hybrid_env.errors import HybridEnvError
from hybrid_env.fine import tcp_pose
from hybrid_env.grasping import (
    APPROACH_HEIGHT,
    PLACE_CLEARANCE,
    grasp_tcp_in_block,
    nominal_block_pose_in_tcp,
)
from hybrid_env.reach import ArmSimulation
from skills import spatial as quat
from skills.demonstrations import Demonstration, RecordingBuffer
from skills.dmp import orientation
from skills.spatial import minimum_jerk, slerp

FloatArray = NDArray[np.float64]

KINDS: tuple[str, ...] = ("grasp", "place", "assembly")
"""The demonstrations of the published experiments."""

START_CONFIGURATIONS: Mapping[str, str] = {
    "grasp": "grasp",
    "place": "assembly",
    "assembly": "home",
}
"""The stored configuration each demonstration starts from."""

DEFAULT_SAMPLE_RATE = 100.0
"""Recording rate (Hz) of the TCP pose, joints and gripper."""

MIN_SAMPLE_RATE = 100.0
"""Slowest accepted recording rate (Hz)."""

DEFAULT_JOINT_DAMPING = 2.0
"""Joint damping ``d`` (N·m·s/rad) of the gravity-compensation mode, added to the model's own."""

CARRY_HEIGHT = 0.15
"""Height (m) above the grasp and placing poses at which the whole-assembly operator carries
the block across."""

MAX_LAG = 0.10
"""Largest distance (m) between the TCP and the hand before the teaching is abandoned (the arm
is blocked, e.g. by a contact)."""

GRIPPER_OPEN = 1.0
GRIPPER_CLOSED = 0.0
"""Gripper commands (the actuator's ``ctrl``): 1 opens fully, 0 lets the elastic band close it."""

GRIPPER_DWELL = 0.8
"""Time (s) the operator holds still while the gripper opens or closes."""

RECORD_KEY = 299
"""GLFW key code of F10: starts and stops a recording in the viewer."""

GRIPPER_KEY = 301
"""GLFW key code of F12: toggles the gripper in the viewer."""


class DemonstratorError(HybridEnvError, ValueError):
    """Base class of the invalid-argument errors of the demonstrator."""


class UnknownDemonstrationError(DemonstratorError):
    """A demonstration kind that is not one of :data:`KINDS`."""


class HumanModelError(DemonstratorError):
    """Invalid parameters of the simulated operator (style, hand or waypoints)."""


class TeachingSpecError(DemonstratorError):
    """Invalid teaching arguments: a sample rate or a hand path that does not fit the model."""


class TeachingError(HybridEnvError, RuntimeError):
    """The simulated demonstration failed: the simulation became unstable or the arm stopped
    following the hand."""


class NoDisplayError(HybridEnvError, RuntimeError):
    """Interactive teaching was asked for where no window can be opened."""


class TeachableArm(ArmSimulation, Protocol):
    """A simulated arm whose controller can be swapped (the low-level env is one).

    Attributes:
        model: the compiled MuJoCo model.
        loop: the loop that applies the active controller at every physics step.
    """

    model: mujoco.MjModel
    loop: ControlLoop


def _check_positive(name: str, value: float, unit: str, *, allow_zero: bool = False) -> float:
    number = float(value)
    valid = math.isfinite(number) and (number >= 0.0 if allow_zero else number > 0.0)
    if not valid:
        bound = ">= 0" if allow_zero else "> 0"
        raise HumanModelError(f"{name} must be a finite number {bound} ({unit}), got {value!r}")
    return number


def _check_interval(name: str, value: tuple[float, float], unit: str) -> tuple[float, float]:
    low, high = (float(v) for v in value)
    if not (math.isfinite(low) and math.isfinite(high) and 0.0 <= low <= high):
        raise HumanModelError(f"{name} must be finite (low, high) with 0 <= low <= high ({unit})")
    return low, high


@dataclass(frozen=True)
class HumanStyle:
    """How the simulated operator moves the hand (see :func:`plan_hand_path`).

    Attributes:
        peak_speed: peak speed (m/s) of a minimum-jerk segment, which lasts
            ``1.875 L / peak_speed`` for a length ``L``.
        peak_angular_speed: peak angular speed (rad/s) of a segment's rotation.
        min_segment_duration: shortest segment (s).
        duration_jitter: relative standard deviation of the segment durations.
        hesitation_probability: chance of a pause before a segment, and again of one halfway
            through it.
        hesitation_duration: range (s) of a pause's length, drawn uniformly.
        overshoot: mean overshoot past a waypoint, as a fraction of the segment length.
        overshoot_spread: standard deviation of the overshoot and of the sideways miss, as a
            fraction of the segment length.
        correction_duration: time (s) to correct an overshoot back onto the waypoint.
        wander: standard deviation (m, per axis) of the hand's low-frequency (< 1.5 Hz)
            deviation from its path at peak speed; it scales with the hand's speed and vanishes
            at rest (signal-dependent noise).
        tremor: standard deviation (m, per axis) of the hand's 8-12 Hz physiological tremor.
        rotational_tremor: standard deviation (rad, per axis) of the tremor's rotation.

    Raises:
        HumanModelError: a negative, non-finite or inconsistent parameter.
    """

    peak_speed: float = 0.08
    peak_angular_speed: float = 0.5
    min_segment_duration: float = 0.6
    duration_jitter: float = 0.15
    hesitation_probability: float = 0.3
    hesitation_duration: tuple[float, float] = (0.2, 0.6)
    overshoot: float = 0.03
    overshoot_spread: float = 0.01
    correction_duration: float = 0.4
    wander: float = 0.001
    tremor: float = 0.0005
    rotational_tremor: float = 0.003

    def __post_init__(self) -> None:
        for name, unit in (
            ("peak_speed", "m/s"),
            ("peak_angular_speed", "rad/s"),
            ("min_segment_duration", "s"),
            ("correction_duration", "s"),
        ):
            object.__setattr__(self, name, _check_positive(name, getattr(self, name), unit))
        for name, unit in (
            ("duration_jitter", "fraction"),
            ("overshoot", "fraction"),
            ("overshoot_spread", "fraction"),
            ("wander", "m"),
            ("tremor", "m"),
            ("rotational_tremor", "rad"),
        ):
            value = _check_positive(name, getattr(self, name), unit, allow_zero=True)
            object.__setattr__(self, name, value)
        if not 0.0 <= float(self.hesitation_probability) <= 1.0:
            raise HumanModelError(
                f"hesitation_probability must be in [0, 1], got {self.hesitation_probability!r}"
            )
        object.__setattr__(
            self,
            "hesitation_duration",
            _check_interval("hesitation_duration", self.hesitation_duration, "s"),
        )


FOCUSED = HumanStyle()
"""An operator demonstrating a short motion in front of them: slow, careful, little noise."""

AWKWARD = HumanStyle(
    peak_speed=0.25,
    peak_angular_speed=0.6,
    min_segment_duration=0.8,
    duration_jitter=0.25,
    hesitation_probability=0.6,
    hesitation_duration=(0.4, 1.5),
    overshoot=0.05,
    overshoot_spread=0.025,
    correction_duration=0.6,
    wander=0.005,
    tremor=0.0008,
    rotational_tremor=0.005,
)
"""An operator guiding the whole workspace-wide assembly: reaching and contorted (published
Fig. 9), so more hesitations, overshoot and wander."""

AWKWARD_APPROACH = replace(
    AWKWARD, peak_speed=0.06, overshoot=0.03, overshoot_spread=0.01, wander=0.002
)
"""The same operator slowing down for the descents onto the grasp and the placing pose."""

MAX_CARRY_ARC = math.pi / 3.0
"""Largest bearing change (rad) about the robot base between the via points of a carry."""

TREMOR_BAND = (8.0, 12.0)
"""Band (Hz) of the physiological tremor."""

WANDER_CUTOFF = 1.5
"""Upper frequency (Hz) of the hand's wander."""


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
        dwell = _check_positive("dwell", self.dwell, "s", allow_zero=True)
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
    dt = _check_positive("dt", dt, "s")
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


@dataclass(frozen=True)
class SimulatedHand:
    """The operator's grip on the TCP: a spring-damper wrench toward the hand's pose.

    Attributes:
        stiffness: translational stiffness ``K_t`` (N/m).
        damping: translational damping ``D_t`` (N·s/m).
        rotational_stiffness: rotational stiffness ``K_r`` (N·m/rad).
        rotational_damping: rotational damping ``D_r`` (N·m·s/rad).

    Raises:
        HumanModelError: a non-positive stiffness or a negative damping.
    """

    stiffness: float = 400.0
    damping: float = 40.0
    rotational_stiffness: float = 20.0
    rotational_damping: float = 1.0

    def __post_init__(self) -> None:
        _check_positive("stiffness", self.stiffness, "N/m")
        _check_positive("rotational_stiffness", self.rotational_stiffness, "N·m/rad")
        _check_positive("damping", self.damping, "N·s/m", allow_zero=True)
        _check_positive("rotational_damping", self.rotational_damping, "N·m·s/rad", allow_zero=True)

    def wrench(
        self,
        position: FloatArray,
        quaternion: FloatArray,
        twist: FloatArray,
        hand: HandPath,
        k: int,
    ) -> tuple[FloatArray, FloatArray]:
        """Force (N) and torque (N·m), world frame, that the hand at sample ``k`` exerts.

        Args:
            position: TCP position (3,), m.
            quaternion: TCP attitude (4,), w-x-y-z.
            twist: TCP angular then linear velocity (6,), rad/s and m/s, world axes (the
                layout of ``mj_objectVelocity``).
            hand: the hand path.
            k: the sample index.
        """
        rotation = np.empty(3)
        error = np.empty(4)
        inverse = np.empty(4)
        mujoco.mju_negQuat(inverse, quaternion)
        mujoco.mju_mulQuat(error, hand.quaternion[k], inverse)
        mujoco.mju_quat2Vel(rotation, error, 1.0)
        force = self.stiffness * (hand.position[k] - position) + self.damping * (
            hand.velocity[k] - twist[3:]
        )
        torque = self.rotational_stiffness * rotation + self.rotational_damping * (
            hand.angular_velocity[k] - twist[:3]
        )
        return force, torque


@dataclass(frozen=True)
class TeachingResult:
    """A simulated kinesthetic demonstration and how the hand produced it.

    Attributes:
        demonstration: the recorded TCP path (with joints and gripper command).
        hand_position: the hand's position at every recorded sample (N, 3), m, world frame.
        hand_quaternion: the hand's attitude at every recorded sample (N, 4), w-x-y-z.
        peak_force: largest force (N) the hand exerted on the TCP.
        peak_torque: largest torque (N·m) the hand exerted on the TCP.
    """

    demonstration: Demonstration
    hand_position: FloatArray
    hand_quaternion: FloatArray
    peak_force: float
    peak_torque: float


def _sample_stride(sim: TeachableArm, sample_rate: float) -> int:
    dt = float(sim.model.opt.timestep)
    rate = float(sample_rate)
    if not (math.isfinite(rate) and rate >= MIN_SAMPLE_RATE):
        raise TeachingSpecError(
            f"sample_rate must be at least {MIN_SAMPLE_RATE:g} Hz, got {sample_rate!r}"
        )
    stride = 1.0 / (rate * dt)
    if abs(stride - round(stride)) > 1e-9 or round(stride) < 1:
        raise TeachingSpecError(
            f"the sampling period 1/{rate:g} s must be a whole number of {dt} s physics steps "
            "(e.g. 100, 200, 250, 500 or 1000 Hz)"
        )
    return round(stride)


def _tcp_state(sim: TeachableArm, twist: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The TCP position (m) and quaternion of the last forward pass; fills ``twist``."""
    site = sim.scene.tcp_site
    attitude = np.empty(4)
    mujoco.mju_mat2Quat(attitude, sim.data.site_xmat[site])
    mujoco.mj_objectVelocity(sim.model, sim.data, mujoco.mjtObj.mjOBJ_SITE, site, twist, 0)
    return sim.data.site_xpos[site].copy(), attitude


def _record(sim: TeachableArm, buffer: RecordingBuffer, t: float) -> None:
    """Append the current state at time ``t`` (s), kinematics brought up to date first."""
    mujoco.mj_kinematics(sim.model, sim.data)
    scene = sim.scene
    attitude = np.empty(4)
    mujoco.mju_mat2Quat(attitude, sim.data.site_xmat[scene.tcp_site])
    position = sim.data.site_xpos[scene.tcp_site].copy()
    buffer.append(
        t,
        position,
        attitude,
        sim.data.qpos[scene.arm_qpos],
        float(sim.data.ctrl[scene.gripper_actuator]),
    )


def gravity_compensation(sim: TeachableArm, damping: float) -> GravityCompensation:
    """The gravity-compensation controller of ``sim``'s robot with joint damping (N·m·s/rad)."""
    try:
        return GravityCompensation(sim.scene.robot.model, damping=damping)
    except ValueError as exc:
        raise TeachingSpecError(f"joint damping: {exc}") from exc


def teach(
    sim: TeachableArm,
    path: HandPath,
    hand: SimulatedHand | None = None,
    *,
    sample_rate: float = DEFAULT_SAMPLE_RATE,
    joint_damping: float = DEFAULT_JOINT_DAMPING,
) -> TeachingResult:
    """Record a demonstration: the hand guides the arm in gravity-compensation mode.

    The impedance controller hands over to gravity compensation, the hand's wrench
    (:meth:`SimulatedHand.wrench`) acts at the TCP at every physics step, the gripper follows
    the path's command, and the state is recorded every ``1 / sample_rate`` s (the first sample
    before the hand moves). Afterwards the applied forces are cleared and the impedance
    controller takes the arm back where it is.

    Args:
        sim: the simulated arm, at rest where the hand takes hold (the path's start).
        path: the hand path, sampled at the physics timestep.
        hand: the operator's grip; default :class:`SimulatedHand`.
        sample_rate: recording rate (Hz), >= :data:`MIN_SAMPLE_RATE`, a whole number of
            physics steps per sample.
        joint_damping: damping ``d`` (N·m·s/rad) of the gravity-compensation mode.

    Returns:
        The recording and the hand's path at the recorded samples.

    Raises:
        TeachingSpecError: a bad sample rate or damping, or a path of another timestep.
        TeachingError: the simulation became unstable, or the TCP fell :data:`MAX_LAG` behind
            the hand.
    """
    hand = SimulatedHand() if hand is None else hand
    stride = _sample_stride(sim, sample_rate)
    dt = float(sim.model.opt.timestep)
    if abs(path.dt - dt) > 1e-12:
        raise TeachingSpecError(f"the hand path has step {path.dt} s, the physics {dt} s")
    compensation = gravity_compensation(sim, joint_damping)
    model, data, scene = sim.model, sim.data, sim.scene
    body = int(model.site_bodyid[scene.tcp_site])
    buffer = RecordingBuffer(
        record_joint_positions=True, record_gripper=True, capacity=len(path) // stride + 2
    )
    twist = np.empty(6)
    peak_force = peak_torque = 0.0
    data.ctrl[scene.gripper_actuator] = path.gripper[0]
    _record(sim, buffer, 0.0)
    sim.loop.switch(compensation, data)
    try:
        for k in range(1, len(path)):
            position, attitude = _tcp_state(sim, twist)
            lag = float(np.linalg.norm(path.position[k - 1] - position))
            if lag > MAX_LAG:
                raise TeachingError(
                    f"the TCP is {lag:.3f} m from the hand at t = {(k - 1) * dt:.3f} s "
                    f"(more than {MAX_LAG} m): the arm is blocked"
                )
            force, torque = hand.wrench(position, attitude, twist, path, k)
            peak_force = max(peak_force, float(np.linalg.norm(force)))
            peak_torque = max(peak_torque, float(np.linalg.norm(torque)))
            data.qfrc_applied[:] = 0.0
            mujoco.mj_applyFT(model, data, force, torque, position, body, data.qfrc_applied)
            data.ctrl[scene.gripper_actuator] = path.gripper[k]
            sim.physics_step()
            if sim.sim_unstable:
                raise TeachingError(f"the simulation became unstable at t = {k * dt:.3f} s")
            if k % stride == 0:
                _record(sim, buffer, k * dt)
    finally:
        data.qfrc_applied[:] = 0.0
        sim.loop.switch(sim.controller, data)
    samples = np.arange(0, len(path), stride)[: len(buffer)]
    return TeachingResult(
        demonstration=buffer.to_demonstration(normalise=True),
        hand_position=path.position[samples].copy(),
        hand_quaternion=path.quaternion[samples].copy(),
        peak_force=peak_force,
        peak_torque=peak_torque,
    )


def start_at(sim: TeachableArm, q: ArrayLike) -> None:
    """Put the arm at rest at ``q`` (rad), the gripper closed, the blocks in the feeder, and let
    the impedance controller hold it there (reference = the TCP pose at ``q``).

    Raises:
        TeachingSpecError: ``q`` is not 7 finite joint positions.
    """
    joints = np.asarray(q, dtype=float)
    if joints.shape != (7,) or not np.all(np.isfinite(joints)):
        raise TeachingSpecError(f"q must be 7 finite joint positions (rad), got {joints}")
    scene, data = sim.scene, sim.data
    scene.reset(data, joints)
    if sim.loop.controller is not sim.controller:
        sim.loop.switch(sim.controller, data)
    robot = scene.robot
    zero = np.zeros(7)
    sim.controller.reset(
        joints, zero, tau=pin.nonLinearEffects(robot.model, robot.data, joints, zero)
    )


def grasp_pose(sim: TeachableArm, block: int = 0) -> tuple[FloatArray, FloatArray]:
    """The TCP's world pose (m, w-x-y-z) grasping placed block ``block`` where it lies now."""
    body = sim.scene.block_bodies[block]
    offset, rotation = grasp_tcp_in_block(sim.scene, block)
    position, attitude = np.empty(3), np.empty(4)
    mujoco.mju_mulPose(
        position, attitude, sim.data.xpos[body], sim.data.xquat[body], offset, rotation
    )
    return position, attitude


def place_pose(
    sim: TeachableArm, block: int = 0, clearance: float = PLACE_CLEARANCE
) -> tuple[FloatArray, FloatArray]:
    """The TCP's world pose (m, w-x-y-z) that holds block ``block``, at its nominal in-hand
    pose (:func:`hybrid_env.collision.nominal_block_pose_in_tcp`), ``clearance`` m above its
    target."""
    target_position, target_quaternion = sim.scene.target_pose(block)
    target_position = target_position + np.array([0.0, 0.0, clearance])
    in_hand_position, in_hand_quaternion = nominal_block_pose_in_tcp(sim.scene, block)
    inverse_position, inverse_quaternion = np.empty(3), np.empty(4)
    mujoco.mju_negPose(inverse_position, inverse_quaternion, in_hand_position, in_hand_quaternion)
    position, attitude = np.empty(3), np.empty(4)
    mujoco.mju_mulPose(
        position,
        attitude,
        target_position,
        target_quaternion,
        inverse_position,
        inverse_quaternion,
    )
    return position, attitude


def _above(pose: tuple[FloatArray, FloatArray], height: float) -> tuple[FloatArray, FloatArray]:
    return pose[0] + np.array([0.0, 0.0, height]), pose[1]


def _demonstrate(
    sim: TeachableArm,
    start: ArrayLike,
    waypoints: Callable[[], list[Waypoint]],
    style: HumanStyle,
    rng: np.random.Generator,
    hand: SimulatedHand | None,
    sample_rate: float,
    gripper: float = GRIPPER_CLOSED,
) -> TeachingResult:
    """Start at ``start`` with the gripper at ``gripper`` (given time to get there while the
    impedance controller holds the arm), then teach the path through ``waypoints()``."""
    start_at(sim, start)
    sim.data.ctrl[sim.scene.gripper_actuator] = gripper
    for _ in range(round(GRIPPER_DWELL / float(sim.model.opt.timestep))):
        sim.physics_step()
    position, attitude = tcp_pose(sim)
    path = plan_hand_path(
        position,
        attitude,
        waypoints(),
        style,
        rng,
        dt=float(sim.model.opt.timestep),
        gripper=gripper,
    )
    return teach(sim, path, hand, sample_rate=sample_rate)


def grasp_demonstration(
    sim: TeachableArm,
    configurations: Mapping[str, ArrayLike],
    rng: np.random.Generator,
    *,
    style: HumanStyle = FOCUSED,
    hand: SimulatedHand | None = None,
    sample_rate: float = DEFAULT_SAMPLE_RATE,
) -> TeachingResult:
    """The focused grasp demonstration: from the ``grasp`` configuration down to the grasp.

    With the gripper already open, the operator guides the TCP about 10 cm down to the grasp
    pose of the block lying in the feeder (:func:`grasp_pose`) and closes the gripper on it.

    Args:
        sim: the simulated work cell (a reset low-level env).
        configurations: stored joint configurations (rad) by name; needs ``grasp``.
        rng: the operator's randomness.
        style: how the operator moves.
        hand: the operator's grip.
        sample_rate: recording rate (Hz).
    """

    def waypoints() -> list[Waypoint]:
        return [Waypoint(*grasp_pose(sim), gripper=GRIPPER_CLOSED, dwell=GRIPPER_DWELL)]

    return _demonstrate(
        sim,
        configurations["grasp"],
        waypoints,
        style,
        rng,
        hand,
        sample_rate,
        gripper=GRIPPER_OPEN,
    )


def place_demonstration(
    sim: TeachableArm,
    configurations: Mapping[str, ArrayLike],
    rng: np.random.Generator,
    *,
    style: HumanStyle = FOCUSED,
    hand: SimulatedHand | None = None,
    sample_rate: float = DEFAULT_SAMPLE_RATE,
) -> TeachingResult:
    """The focused place demonstration: from the ``assembly`` configuration to the placing pose.

    The operator guides the TCP down to :func:`place_pose` (recorded without a block: only the
    TCP path matters) and opens the gripper there.

    Args:
        sim: the simulated work cell (a reset low-level env).
        configurations: stored joint configurations (rad) by name; needs ``assembly``.
        rng: the operator's randomness.
        style: how the operator moves.
        hand: the operator's grip.
        sample_rate: recording rate (Hz).
    """

    def waypoints() -> list[Waypoint]:
        return [Waypoint(*place_pose(sim), gripper=GRIPPER_OPEN, dwell=GRIPPER_DWELL)]

    return _demonstrate(sim, configurations["assembly"], waypoints, style, rng, hand, sample_rate)


def carry_waypoints(
    base: ArrayLike,
    start: tuple[FloatArray, FloatArray],
    end: tuple[FloatArray, FloatArray],
    max_arc: float = MAX_CARRY_ARC,
) -> list[Waypoint]:
    """Via poses for carrying around the robot base from ``start`` to ``end`` (both excluded).

    A person carries the arm around its base rather than through it: the via points lie on the
    arc about the base's vertical axis from the start's bearing to the end's, at most
    ``max_arc`` rad apart, with radius and height interpolated linearly. The arc is the shorter
    one, through the front (+x) when both are equally short. The attitude turns with the bearing,
    and the rest of the change from the start attitude to the end's is spread along the arc.

    Args:
        base: a point (3,) on the base's vertical axis (m, world).
        start: the pose (position m, quaternion w-x-y-z) the carry starts from.
        end: the pose the carry ends at.
        max_arc: largest bearing change (rad) between consecutive poses.
    """
    centre = np.asarray(base, dtype=float)
    offsets = [pose[0][:2] - centre[:2] for pose in (start, end)]
    bearings = [math.atan2(float(o[1]), float(o[0])) for o in offsets]
    radii = [float(np.hypot(*o)) for o in offsets]
    sweep = math.remainder(bearings[1] - bearings[0], 2.0 * math.pi)
    if abs(abs(sweep) - math.pi) < 1e-6:
        middle = bearings[0] + sweep / 2.0
        sweep = sweep if math.cos(middle) >= 0.0 else -sweep
    count = max(1, math.ceil(abs(sweep) / max_arc))
    turn = quat.from_rotation_vector(np.array([0.0, 0.0, sweep]))
    residual = quat.multiply(quat.conjugate(turn), end[1])
    vias = []
    for i in range(1, count):
        u = i / count
        bearing = bearings[0] + u * sweep
        radius = radii[0] + u * (radii[1] - radii[0])
        height = float(start[0][2] + u * (end[0][2] - start[0][2]))
        position = centre + np.array(
            [radius * math.cos(bearing), radius * math.sin(bearing), height - centre[2]]
        )
        rotation = quat.from_rotation_vector(np.array([0.0, 0.0, u * sweep]))
        attitude = quat.multiply(rotation, slerp(start[1], residual, np.array([u]))[0])
        vias.append(Waypoint(position, quat.normalise(attitude)))
    return vias


def assembly_demonstration(
    sim: TeachableArm,
    configurations: Mapping[str, ArrayLike],
    rng: np.random.Generator,
    *,
    style: HumanStyle = AWKWARD,
    approach_style: HumanStyle = AWKWARD_APPROACH,
    hand: SimulatedHand | None = None,
    sample_rate: float = DEFAULT_SAMPLE_RATE,
) -> TeachingResult:
    """The whole assembly in one demonstration (for the DMP-only strategy).

    From ``home``: over the feeder (:data:`APPROACH_HEIGHT` above the grasp; the gripper
    opens), down to the grasp (it closes on the block), up to :data:`CARRY_HEIGHT`, around the
    robot (:func:`carry_waypoints`) to the same height over the slot and down to the placing
    pose (it opens). The two descents are made with ``approach_style``.

    Args:
        sim: the simulated work cell (a reset low-level env).
        configurations: stored joint configurations (rad) by name; needs ``home``.
        rng: the operator's randomness.
        style: how the operator moves.
        approach_style: how the operator moves down to the grasp and to the placing pose.
        hand: the operator's grip.
        sample_rate: recording rate (Hz).
    """

    def waypoints() -> list[Waypoint]:
        base = sim.scene.robot.base_position
        home = tcp_pose(sim)
        grasp = grasp_pose(sim)
        place = place_pose(sim)
        over_feeder = _above(grasp, APPROACH_HEIGHT)
        lifted = _above(grasp, CARRY_HEIGHT)
        over_slot = _above(place, CARRY_HEIGHT)
        return [
            *carry_waypoints(base, home, over_feeder),
            Waypoint(*over_feeder, gripper=GRIPPER_OPEN, dwell=GRIPPER_DWELL),
            Waypoint(*grasp, gripper=GRIPPER_CLOSED, dwell=GRIPPER_DWELL, style=approach_style),
            Waypoint(*lifted),
            *carry_waypoints(base, lifted, over_slot),
            Waypoint(*over_slot),
            Waypoint(*place, gripper=GRIPPER_OPEN, dwell=GRIPPER_DWELL, style=approach_style),
        ]

    return _demonstrate(sim, configurations["home"], waypoints, style, rng, hand, sample_rate)


DemonstrationFunction = Callable[..., TeachingResult]

DEMONSTRATIONS: Mapping[str, DemonstrationFunction] = {
    "grasp": grasp_demonstration,
    "place": place_demonstration,
    "assembly": assembly_demonstration,
}
"""The demonstration of each kind in :data:`KINDS`."""


def demonstrate(
    kind: str,
    sim: TeachableArm,
    configurations: Mapping[str, ArrayLike],
    seed: int,
    *,
    sample_rate: float = DEFAULT_SAMPLE_RATE,
) -> TeachingResult:
    """Record the demonstration ``kind`` with the operator's randomness seeded by ``seed``.

    Raises:
        UnknownDemonstrationError: ``kind`` is not one of :data:`KINDS`.
        TeachingSpecError: a configuration the demonstration starts from is missing.
    """
    if kind not in DEMONSTRATIONS:
        raise UnknownDemonstrationError(
            f"unknown demonstration {kind!r}; accepted: {', '.join(KINDS)}"
        )
    needed = START_CONFIGURATIONS[kind]
    if needed not in configurations:
        raise TeachingSpecError(f"demonstration {kind!r} needs the configuration {needed!r}")
    rng = np.random.default_rng(seed)
    return DEMONSTRATIONS[kind](sim, configurations, rng, sample_rate=sample_rate)


def display_available() -> bool:
    """Whether a window can be opened (an X11 or Wayland display; always on macOS, Windows)."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def teach_interactive(
    sim: TeachableArm,
    start: ArrayLike,
    out: str | os.PathLike[str],
    *,
    sample_rate: float = DEFAULT_SAMPLE_RATE,
    joint_damping: float = DEFAULT_JOINT_DAMPING,
    report: Callable[[str], None] = print,
) -> Demonstration | None:
    """Teach by dragging the arm in the MuJoCo viewer (see the module documentation for keys).

    The arm starts at rest at ``start`` (rad) in gravity-compensation mode. **F10** starts a
    recording and **F10** again stops it and writes it to ``out`` (atomically; a later
    recording overwrites it); **F12** toggles the gripper. Closing the window ends the session;
    a recording still running is then stopped and written.

    Args:
        sim: the simulated work cell (a reset low-level env).
        start: the joint configuration (rad) to start from.
        out: the demonstration file (npz).
        sample_rate: recording rate (Hz).
        joint_damping: damping (N·m·s/rad) of the gravity-compensation mode.
        report: where messages go.

    Returns:
        The last demonstration written, or None if none was recorded.

    Raises:
        NoDisplayError: no display to open the viewer on.
        TeachingSpecError: a bad sample rate or damping.
    """
    if not display_available():
        raise NoDisplayError(
            "interactive teaching needs a display (DISPLAY / WAYLAND_DISPLAY is not set); "
            "record headless with the simulated hand instead"
        )
    import mujoco.viewer

    stride = _sample_stride(sim, sample_rate)
    compensation = gravity_compensation(sim, joint_damping)
    start_at(sim, start)
    model, data, scene = sim.model, sim.data, sim.scene
    sim.loop.switch(compensation, data)
    keys: list[int] = []
    lock = threading.Lock()

    def on_key(keycode: int) -> None:
        if keycode in (RECORD_KEY, GRIPPER_KEY):
            with lock:
                keys.append(keycode)

    buffer: RecordingBuffer | None = None
    began = 0.0
    steps = 0
    written: Demonstration | None = None

    def finish() -> None:
        nonlocal buffer, written
        if buffer is None:
            return
        if len(buffer) < 10:
            report("recording too short (fewer than 10 samples); nothing written")
        else:
            written = buffer.to_demonstration(normalise=True)
            written.save(Path(out))
            report(
                f"wrote {out}: {written.duration:.2f} s, {written.path_length:.3f} m, "
                f"{len(written)} samples"
            )
        buffer = None

    report(
        "double-click the gripper and drag it with Ctrl + right mouse button; "
        "F10 starts/stops recording, F12 toggles the gripper; close the window to quit"
    )
    frame_steps = 16
    try:
        with mujoco.viewer.launch_passive(model, data, key_callback=on_key) as viewer:
            while viewer.is_running():
                tick = time.perf_counter()
                with lock:
                    pressed, keys[:] = list(keys), []
                for key in pressed:
                    if key == GRIPPER_KEY:
                        opening = float(data.ctrl[scene.gripper_actuator]) < 0.5
                        data.ctrl[scene.gripper_actuator] = (
                            GRIPPER_OPEN if opening else GRIPPER_CLOSED
                        )
                    elif buffer is None:
                        buffer = RecordingBuffer(record_joint_positions=True, record_gripper=True)
                        began, steps = float(data.time), 0
                        report("recording")
                    else:
                        finish()
                with viewer.lock():
                    for _ in range(frame_steps):
                        sim.physics_step()
                        steps += 1
                        if buffer is not None and steps % stride == 0:
                            _record(sim, buffer, float(data.time) - began)
                viewer.sync()
                remaining = frame_steps * model.opt.timestep - (time.perf_counter() - tick)
                if remaining > 0.0:
                    time.sleep(remaining)
    finally:
        finish()
        sim.loop.switch(sim.controller, data)
    return written
