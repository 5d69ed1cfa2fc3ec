"""The one guarded path from a skill's desired reference to the Cartesian impedance controller.

Every skill (the DMP follower, the path follower, the straight move, the low-level env's RL
actions) hands its desired reference pose to a :class:`ReferenceGuard` before the controller
sees it. Given the desired pose ``(p_d, q_d)`` and the measured TCP pose ``(p, q)`` the guard

1. keeps the reference position inside the workspace box (by default the cell: nothing below
   the table top, nothing beyond the arm's reach): :math:`p_w = \\mathrm{clip}(p_d, low, high)`;
2. bounds the lead :math:`l = p_w - p` by scaling it, direction kept, by
   :math:`s = \\min(1, L / |l|, \\min_i F_i / (K_i |l_i|))`: the lead limit ``L`` and the force
   limit ``F`` that the stiffness ``K`` may produce (:math:`K_i |l_i| ≤ F_i`, the part of the
   controller's wrench limit ``max_wrench`` that the lead sets);
3. bounds the rotation lead :math:`r` (the world-frame rotation vector of :math:`q_d ⊗ q^{-1}`,
   as the controller's pose error) by the angle limit and the torque limit alike.

A held-back reference is passed without its feed-forward twist (the damping term would push on
where the reference no longer goes). The guard reports which constraint limits it now
(:class:`Limitation`: its name, the desired value and the limit), for how long it has limited
without a break, and the pressing wrench estimate :math:`K ⊙ (l, r)` (N, N·m) of the clamped
lead. A skill whose reference has been held back for longer than ``hold_time`` fails with
:attr:`ReferenceGuard.reason`.

Frames and units: world frame; metres, radians, seconds, N, N·m; quaternions (w, x, y, z).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated

import numpy as np
from pydantic import Field, model_validator

from hybrid_env.control.errors import GainError, finite_floats
from hybrid_env.control.impedance import CartesianImpedanceController
from hybrid_env.scene.layout import TABLE_TOP
from skills import spatial
from skills.schema import StrictModel

MAX_REFERENCE_LEAD = 0.05
"""Default farthest (m) the reference position may run ahead of the measured TCP."""
MAX_ROTATION_LEAD = 0.5
"""Default largest angle (rad) between the reference and the measured TCP orientation."""
MAX_FORCE = 150.0
"""Default largest force (N) per world axis that the stiffness may make of the lead."""
MAX_TORQUE = 30.0
"""Default largest torque (N·m) per world axis that the rotational stiffness may make."""
CELL_REACH = 1.5
"""Half-width (m) of the default box around the robot base and its height above the table top:
beyond either arm's TCP (the iiwa 14's stretched arm puts it 1.42 m above the base)."""
WORKSPACE_LOW = [-CELL_REACH, -CELL_REACH, TABLE_TOP]
WORKSPACE_HIGH = [CELL_REACH, CELL_REACH, TABLE_TOP + CELL_REACH]
"""Default box (m, world; the base stands at (0, 0, table top)) that bounds the reference
position: the cell, nothing below the table top. The low-level env's RL actions move their
reference within a smaller box over the table first (:mod:`hybrid_env.envs.actions`)."""
HOLD_TIME = 0.5
"""Default time (s) a skill's reference may be held back without a break before it fails."""
INSIDE = 1e-9
"""Distance (m) by which a desired position may lie outside the box and count as inside."""
TIME_TOLERANCE = 1e-9
"""Time (s) by which :attr:`ReferenceGuard.limited_for` may fall short of the hold time and
count as reaching it (sums of 1 ms timesteps are not exact)."""

Positive = Annotated[float, Field(gt=0.0)]
Triple = Annotated[list[float], Field(min_length=3, max_length=3)]


class GuardLimits(StrictModel, frozen=True):
    """The guard's limits (see the module documentation); ``inf`` switches a limit off.

    Attributes:
        max_lead: ``L``, largest reference lead (m).
        max_rotation_lead: largest reference rotation lead (rad).
        max_force: ``F`` per world axis (N); also the controller's ``max_wrench`` (x, y, z).
        max_torque: per world axis (N·m); also the controller's ``max_wrench`` (rx, ry, rz).
        workspace_low, workspace_high: the box (m, world) of the reference position.
        hold_time: how long (s) a skill's reference may be held back before it fails.
    """

    max_lead: Positive = MAX_REFERENCE_LEAD
    max_rotation_lead: Positive = MAX_ROTATION_LEAD
    max_force: Positive = MAX_FORCE
    max_torque: Positive = MAX_TORQUE
    workspace_low: Triple = WORKSPACE_LOW
    workspace_high: Triple = WORKSPACE_HIGH
    hold_time: Positive = HOLD_TIME

    @model_validator(mode="after")
    def _box(self) -> GuardLimits:
        if not all(lo < hi for lo, hi in zip(self.workspace_low, self.workspace_high, strict=True)):
            raise GainError(
                f"workspace_low {self.workspace_low} must lie below workspace_high "
                f"{self.workspace_high} on every axis"
            )
        return self

    @property
    def max_wrench(self) -> np.ndarray:
        """The controller's wrench limit ``W`` (6,): :attr:`max_force` then :attr:`max_torque`."""
        return np.repeat([self.max_force, self.max_torque], 3)


@dataclass(frozen=True)
class Limitation:
    """A constraint that held the reference back.

    Attributes:
        constraint: ``"workspace"``, ``"lead"``, ``"wrench"``, ``"rotation_lead"`` or
            ``"torque"``.
        value: what the desired reference asked (m, rad, N or N·m; for the workspace the
            desired coordinate outside the box).
        limit: the limit it met, in the same unit.
        unit: ``"m"``, ``"rad"``, ``"N"`` or ``"N·m"``.
        axis: the world axis (0-2) of a workspace or wrench limit, else None.
    """

    constraint: str
    value: float
    limit: float
    unit: str
    axis: int | None = None

    def describe(self) -> str:
        """One phrase, e.g. ``"workspace limit: z 0.650 m below 0.750 m"``."""
        if self.constraint == "workspace":
            side = "below" if self.value < self.limit else "above"
            name = "xyz"[self.axis or 0]
            return f"workspace limit: {name} {self.value:.3f} m {side} {self.limit:.3f} m"
        where = f" along {'xyz'[self.axis]}" if self.axis is not None else ""
        return (
            f"{self.constraint.replace('_', ' ')} limit{where}: "
            f"{self.value:.3f} {self.unit} > {self.limit:.3f} {self.unit}"
        )


@dataclass(frozen=True)
class GuardedReference:
    """The reference the controller gets: position (m), quaternion (w, x, y, z), twist (6,)."""

    position: np.ndarray
    quaternion: np.ndarray
    twist: np.ndarray | None


class ReferenceGuard:
    """Clamps desired references against the measured TCP (see the module documentation).

    Args:
        limits: the limits.
    """

    def __init__(self, limits: GuardLimits | None = None) -> None:
        self.limits = limits or GuardLimits()
        self._low = tuple(map(float, self.limits.workspace_low))
        self._high = tuple(map(float, self.limits.workspace_high))
        self._force = tuple(self.limits.max_wrench[:3].tolist())
        self._torque = tuple(self.limits.max_wrench[3:].tolist())
        self._kernel_limits = (
            np.array(self._low),
            np.array(self._high),
            np.array(self._force + self._torque),
            float(self.limits.max_lead),
            float(self.limits.max_rotation_lead),
        )
        self._lead: spatial.VectorTuple = (0.0, 0.0, 0.0)
        self._rotation: spatial.VectorTuple = (0.0, 0.0, 0.0)
        self._stiffness: tuple[float, ...] = (0.0,) * 6
        self._since: float | None = None
        self._time = 0.0
        self.limitations: tuple[Limitation, ...] = ()
        """What held the last reference back (empty when nothing did)."""

    def reset(self) -> None:
        """Forget the limiting history (a new episode)."""
        self._since = None
        self._time = 0.0
        self.limitations = ()
        self._lead = self._rotation = (0.0, 0.0, 0.0)

    @property
    def limiting(self) -> bool:
        """Whether the last reference was held back."""
        return bool(self.limitations)

    @property
    def limited_for(self) -> float:
        """How long (s) the references have been held back without a break, up to the last."""
        return 0.0 if self._since is None else self._time - self._since

    @property
    def exceeded(self) -> bool:
        """Whether the references have been held back for :attr:`GuardLimits.hold_time`."""
        held = self.limited_for >= self.limits.hold_time - TIME_TOLERANCE
        return self._since is not None and held

    @property
    def pressing_wrench(self) -> np.ndarray:
        """``K ⊙ (l, r)`` of the last clamped lead (N, then N·m; world axes): what the
        impedance presses with while the TCP is held where it is."""
        return np.array(self._stiffness) * np.array((*self._lead, *self._rotation))

    @property
    def reason(self) -> str:
        """Why a skill fails on the guard: the constraint, its value and limit, how long."""
        if not self.limitations:
            return "the reference guard is not limiting"
        force = float(np.linalg.norm(self.pressing_wrench[:3]))
        return (
            f"the reference guard held the reference back for {self.limited_for:.2f} s "
            f"({'; '.join(limit.describe() for limit in self.limitations)}; "
            f"pressing with about {force:.0f} N)"
        )

    def command(
        self,
        controller: CartesianImpedanceController,
        position: np.ndarray,
        quaternion: np.ndarray,
        twist: np.ndarray | None,
        tcp_position: np.ndarray,
        tcp_quaternion: np.ndarray,
        time: float,
    ) -> GuardedReference:
        """Guard a desired reference (see :meth:`apply`, at ``controller``'s target stiffness)
        and set it as ``controller``'s reference; returns what the controller got."""
        guarded = self.apply(
            position,
            quaternion,
            twist,
            tcp_position,
            tcp_quaternion,
            controller.target("stiffness"),
            time,
        )
        controller.set_reference(guarded.position, guarded.quaternion, guarded.twist)
        return guarded

    @property
    def kernel_limits(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
        """For a kernel that makes the guard's checks (:mod:`hybrid_env.envs.stream_kernel`):
        the workspace box's low and high corners (m), the wrench limit (6,: N, then N·m), the
        lead limit (m) and the rotation lead limit (rad), built once (the kernel reads them)."""
        return self._kernel_limits

    def passed(
        self,
        lead: spatial.VectorTuple,
        rotation: spatial.VectorTuple,
        stiffness: tuple[float, ...],
        time: float,
    ) -> None:
        """Record a reference that passed unchanged at the simulated ``time`` (s): its lead
        (m) and rotation lead (rad) on the TCP, at the ``stiffness`` (N/m, then N·m/rad)."""
        self._lead, self._rotation, self._stiffness = lead, rotation, stiffness
        self.limitations = ()
        self._time = time
        self._since = None

    def apply(
        self,
        position: np.ndarray,
        quaternion: np.ndarray,
        twist: np.ndarray | None,
        tcp_position: np.ndarray,
        tcp_quaternion: np.ndarray,
        stiffness: np.ndarray,
        time: float,
    ) -> GuardedReference:
        """The guarded reference for a desired one, given the measured TCP pose.

        Args:
            position, quaternion, twist: the desired reference (m; w, x, y, z; m/s and rad/s
                or None).
            tcp_position, tcp_quaternion: the measured TCP pose.
            stiffness: the controller's stiffness ``K`` (6,): N/m, then N·m/rad.
            time: the simulated time (s), for :attr:`limited_for`.

        Raises:
            TargetError: a pose or stiffness of the wrong shape or with a non-finite entry,
                before the guard's state changes.
        """
        found: list[Limitation] = []
        px, py, pz = finite_floats("reference position", position, 3, "m")
        qw, qx, qy, qz = finite_floats("reference quaternion", quaternion, 4, "w, x, y, z")
        tx, ty, tz = finite_floats("TCP position", tcp_position, 3, "m")
        cw, cx, cy, cz = finite_floats("TCP quaternion", tcp_quaternion, 4, "w, x, y, z")
        k = finite_floats("stiffness", stiffness, 6, "N/m, N·m/rad")
        inside = (
            min(max(px, self._low[0]), self._high[0]),
            min(max(py, self._low[1]), self._high[1]),
            min(max(pz, self._low[2]), self._high[2]),
        )
        outside = (abs(inside[0] - px), abs(inside[1] - py), abs(inside[2] - pz))
        if max(outside) > INSIDE:
            axis = outside.index(max(outside))
            found.append(Limitation("workspace", (px, py, pz)[axis], inside[axis], "m", axis))
        lead = (inside[0] - tx, inside[1] - ty, inside[2] - tz)
        scale = _scale(lead, k[:3], self.limits.max_lead, self._force, found, False)
        self._lead = (lead[0] * scale, lead[1] * scale, lead[2] * scale)
        relative = spatial.multiply_tuple((qw, qx, qy, qz), (cw, -cx, -cy, -cz))
        rotation = _rotation_vector(relative)
        turn = _scale(rotation, k[3:], self.limits.max_rotation_lead, self._torque, found, True)
        self._rotation = (rotation[0] * turn, rotation[1] * turn, rotation[2] * turn)
        if not found:
            self.passed(self._lead, self._rotation, tuple(k), time)
            return GuardedReference(np.array(inside), quaternion, twist)
        self._stiffness = tuple(k)
        self.limitations = tuple(found)
        self._time = time
        if self._since is None:
            self._since = time
        held = quaternion
        if turn < 1.0:
            held = spatial.multiply(spatial.from_rotation_vector(self._rotation), tcp_quaternion)
        return GuardedReference(np.array(self._lead) + tcp_position, held, None)


def _rotation_vector(q: spatial.QuaternionTuple) -> spatial.VectorTuple:
    """:func:`skills.spatial.rotation_vector` of one unit quaternion on Python floats, the same
    operations in the same order (its norm sums ``x² + z²`` first, as numpy's ``einsum`` does),
    so the same result to the bit (a test compares them)."""
    w, x, y, z = q
    norm = math.sqrt((x * x + z * z) + y * y)
    scale = math.atan2(norm, abs(w)) / norm if norm > spatial.SMALL_ANGLE else 1.0 / abs(w)
    signed = -scale if w < 0.0 else scale
    return 2.0 * (signed * x), 2.0 * (signed * y), 2.0 * (signed * z)


def _scale(
    lead: spatial.VectorTuple,
    stiffness: list[float],
    max_norm: float,
    max_wrench: tuple[float, ...],
    found: list[Limitation],
    rotational: bool,
) -> float:
    """The factor ``s ≤ 1`` that brings ``lead`` within its norm and wrench limits; the
    binding limit, if any, is added to ``found``. Python floats: a 3-vector costs numpy more
    in calls than in arithmetic, and these run at every 1 ms step of a skill."""
    lx, ly, lz = lead
    norm = math.sqrt(lx * lx + ly * ly + lz * lz)
    by_norm = max_norm / norm if norm > max_norm else math.inf
    wrench = (abs(stiffness[0] * lx), abs(stiffness[1] * ly), abs(stiffness[2] * lz))
    fx, fy, fz = max_wrench
    if norm <= max_norm and wrench[0] <= fx and wrench[1] <= fy and wrench[2] <= fz:
        return 1.0
    pairs = zip(max_wrench, wrench, strict=True)
    ratio = [limit / w if w > 0.0 else math.inf for limit, w in pairs]
    axis = ratio.index(min(ratio))
    scale = min(1.0, by_norm, ratio[axis])
    if scale >= 1.0:
        return 1.0
    if by_norm <= ratio[axis]:
        name, unit = ("rotation_lead", "rad") if rotational else ("lead", "m")
        found.append(Limitation(name, norm, max_norm, unit))
    else:
        name, unit = ("torque", "N·m") if rotational else ("wrench", "N")
        found.append(Limitation(name, wrench[axis], max_wrench[axis], unit, axis))
    return scale
