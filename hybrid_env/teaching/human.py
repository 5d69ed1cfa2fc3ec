"""The simulated operator: how a person moves the hand that guides the arm.

A :class:`HumanStyle` holds the parameters of the operator's motion (speeds, hesitations,
overshoot, wander and tremor); :data:`FOCUSED`, :data:`AWKWARD` and :data:`AWKWARD_APPROACH`
are the operators of the published demonstrations. The hand path itself is drawn by
:func:`hybrid_env.teaching.hand_path.plan_hand_path`.

Units: metres, radians, seconds, hertz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from hybrid_env.teaching.errors import HumanModelError


def check_positive(name: str, value: float, unit: str, *, allow_zero: bool = False) -> float:
    """``value`` as a float, checked to be finite and > 0 (>= 0 with ``allow_zero``).

    Args:
        name: the parameter's name, for the message.
        value: the parameter's value.
        unit: the parameter's unit, for the message.
        allow_zero: accept 0 as well.

    Raises:
        HumanModelError: a non-finite, negative or (without ``allow_zero``) zero value.
    """
    number = float(value)
    valid = math.isfinite(number) and (number >= 0.0 if allow_zero else number > 0.0)
    if not valid:
        bound = ">= 0" if allow_zero else "> 0"
        raise HumanModelError(f"{name} must be a finite number {bound} ({unit}), got {value!r}")
    return number


def check_interval(name: str, value: tuple[float, float], unit: str) -> tuple[float, float]:
    """``value`` as a (low, high) pair of floats, checked to be finite with 0 <= low <= high.

    Args:
        name: the parameter's name, for the message.
        value: the parameter's (low, high) range.
        unit: the parameter's unit, for the message.

    Raises:
        HumanModelError: a non-finite or inverted range, or a negative bound.
    """
    low, high = (float(v) for v in value)
    if not (math.isfinite(low) and math.isfinite(high) and 0.0 <= low <= high):
        raise HumanModelError(f"{name} must be finite (low, high) with 0 <= low <= high ({unit})")
    return low, high


@dataclass(frozen=True)
class HumanStyle:
    """How the simulated operator moves the hand (see :mod:`~hybrid_env.teaching.hand_path`).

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
            object.__setattr__(self, name, check_positive(name, getattr(self, name), unit))
        for name, unit in (
            ("duration_jitter", "fraction"),
            ("overshoot", "fraction"),
            ("overshoot_spread", "fraction"),
            ("wander", "m"),
            ("tremor", "m"),
            ("rotational_tremor", "rad"),
        ):
            value = check_positive(name, getattr(self, name), unit, allow_zero=True)
            object.__setattr__(self, name, value)
        if not 0.0 <= float(self.hesitation_probability) <= 1.0:
            raise HumanModelError(
                f"hesitation_probability must be in [0, 1], got {self.hesitation_probability!r}"
            )
        object.__setattr__(
            self,
            "hesitation_duration",
            check_interval("hesitation_duration", self.hesitation_duration, "s"),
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

TREMOR_BAND = (8.0, 12.0)
"""Band (Hz) of the physiological tremor."""

WANDER_CUTOFF = 1.5
"""Upper frequency (Hz) of the hand's wander."""
