"""The safety configuration: which monitors run, their thresholds and their stop reactions.

A safety configuration is a YAML file of kind ``safety`` (:class:`SafetyFile`), named after the
real iiwa's safety configuration (KUKA Sunrise.OS): *axis range monitoring* (joint position),
*axis-specific velocity monitoring* (joint speed), *Cartesian velocity monitoring* (TCP speed),
*axis torque monitoring*, *collision detection* (external joint torques from the joint-torque
sensors) and the stop reactions **STOP 0** (immediate: the brakes) and **STOP 1** (controlled:
decelerate along the path, then hold). The joint position, speed and torque limits themselves
are the robot's, read from its MJCF (:func:`hybrid_env.robot.read_limits`); the file sets how
close to them a stop triggers.

Two profiles are stored in ``configs/safety/``: ``default.yaml`` (TCP speed 1.0 m/s) and
``collaborative.yaml`` (TCP speed 0.25 m/s, the reduced speed of ISO 10218-1 5.6 for a person
near the robot). Units: rad, rad/s, rad/s², m/s, N·m, N, s.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import Field

from hybrid_env.resources import config_path
from hybrid_env.safety.errors import SafetyConfigError
from skills.schema import StrictModel, validate

SAFETY_KIND = "safety"
"""The ``kind`` field of a safety configuration file."""
SAFETY_VERSION = 1
"""The ``version`` field of a safety configuration file."""
PROFILES: tuple[str, ...] = ("default", "collaborative")
"""The stored profiles (``configs/safety/<profile>.yaml``)."""

Reaction = Literal["stop0", "stop1"]
"""A stop reaction: ``stop0`` (immediate) or ``stop1`` (controlled, then hold)."""
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
"""A finite number > 0."""
Fraction = Annotated[float, Field(gt=0, le=1)]
"""A fraction of a limit, in (0, 1]."""


class AxisRangeMonitoring(StrictModel, frozen=True):
    """Joint position monitoring: a stop triggers when a joint, braking now at the STOP 1
    deceleration, would come closer than ``margin`` (rad) to its position limit."""

    margin: float = Field(ge=0, allow_inf_nan=False)
    reaction: Reaction


class AxisVelocityMonitoring(StrictModel, frozen=True):
    """Joint speed monitoring: a stop triggers when a joint's speed, extrapolated
    ``lookahead`` s with its current acceleration, reaches ``fraction`` of its limit."""

    fraction: Fraction
    lookahead: float = Field(ge=0, allow_inf_nan=False)
    reaction: Reaction


class CartesianVelocityMonitoring(StrictModel, frozen=True):
    """TCP speed monitoring: a stop triggers when the TCP's linear speed (m/s) reaches
    ``tcp_speed``."""

    tcp_speed: Positive
    reaction: Reaction


class AxisTorqueMonitoring(StrictModel, frozen=True):
    """Joint torque monitoring: a stop triggers when a commanded joint torque stays at or above
    ``fraction`` of its limit for ``duration`` s."""

    fraction: Fraction
    duration: float = Field(ge=0, allow_inf_nan=False)
    reaction: Reaction


class CollisionDetection(StrictModel, frozen=True):
    """Collision detection from the external-torque estimate (the momentum observer's
    ``gain``, 1/s, is the inverse of its time constant): a stop triggers when a joint's external
    torque reaches its threshold ``joint_torque`` (N·m, one per joint), or, if set, the TCP
    force estimate reaches ``tcp_force`` (N)."""

    observer_gain: Positive
    joint_torque: Annotated[list[Positive], Field(min_length=7, max_length=7)]
    tcp_force: Positive | None = None
    reaction: Reaction


class StopReactions(StrictModel, frozen=True):
    """How the stops move the arm: STOP 1 decelerates every joint at ``deceleration``
    (rad/s²) along its path and then holds the stopped configuration, both tracked by a joint
    impedance of natural frequency ``stop1_frequency`` (rad/s); STOP 0 holds the configuration
    where it triggered with the stiffer ``stop0_frequency`` (rad/s), saturating at the torque
    limits (the largest braking torque there is)."""

    deceleration: Positive
    stop1_frequency: Positive
    stop0_frequency: Positive


class SafetyFile(StrictModel, frozen=True):
    """The schema of a safety configuration file (see the module documentation)."""

    kind: Literal[SAFETY_KIND]
    version: Literal[SAFETY_VERSION]
    profile: str
    axis_range: AxisRangeMonitoring
    axis_velocity: AxisVelocityMonitoring
    cartesian_velocity: CartesianVelocityMonitoring
    axis_torque: AxisTorqueMonitoring
    collision: CollisionDetection
    stops: StopReactions


def load_safety(path: str | os.PathLike[str]) -> SafetyFile:
    """Read and validate a safety configuration file.

    Raises:
        SafetyConfigError: unreadable, or a wrong kind, version or field (the message names the
            file and the field).
    """
    path = Path(path)
    try:
        spec = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise SafetyConfigError(f"{path}: cannot read the safety configuration ({exc})") from exc
    return validate(SafetyFile, spec, path, SafetyConfigError)


def profile_path(profile: str) -> Path:
    """``configs/safety/<profile>.yaml`` of a stored profile (:data:`PROFILES`).

    Raises:
        SafetyConfigError: an unknown profile.
    """
    if profile not in PROFILES:
        raise SafetyConfigError(
            f"unknown safety profile {profile!r}; accepted: {', '.join(PROFILES)}"
        )
    return config_path(SAFETY_KIND, f"{profile}.yaml")
