"""The runtime targets of the Cartesian impedance controller and the filters that approach them.

Stiffness ``K``, damping ratios ``ζ``, nullspace stiffness ``K_ns``, damping ratios ``ζ_ns`` and
configuration ``q_ns``, the reference pose and twist and the commanded wrench are set as targets
and approached by the first-order filters of :mod:`hybrid_env.control.filters`, one step per
control cycle; the reference orientation by a slerp step
(:func:`~hybrid_env.control.filters.slerp_step`).

Frames and units: world frame; m, rad, N/m, N·m/rad, m/s, rad/s, N, N·m; quaternions (w, x, y, z).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from hybrid_env.control.errors import (
    TargetError,
    check_choice,
    check_finite,
    check_vector,
    finite_floats,
)
from hybrid_env.control.filters import FilterFactors, FirstOrderFilter
from hybrid_env.control.gains import check_stiffness


class CartesianTargets:
    """Base class of :class:`~hybrid_env.control.CartesianImpedanceController`: its filtered
    runtime targets and the quantities of its damping that depend on the gains only.

    Args:
        n: number of joints.
        factors: the per-cycle filter factors.
        stiffness: ``K``, 6 values: N/m along world x, y, z in [0, 5000], then N·m/rad about
            world x, y, z in [0, 300].
        damping_ratio: ``ζ``, one number or 6, each >= 0.
        nullspace_stiffness: ``K_ns`` (N·m/rad), one number or one per joint, >= 0.
        nullspace_damping_ratio: ``ζ_ns``, one number or one per joint, >= 0.

    Raises:
        GainError: a gain out of range or of the wrong shape.
    """

    def __init__(
        self,
        n: int,
        factors: FilterFactors,
        *,
        stiffness: Sequence[float] | np.ndarray,
        damping_ratio: float | Sequence[float] | np.ndarray,
        nullspace_stiffness: float | Sequence[float] | np.ndarray,
        nullspace_damping_ratio: float | Sequence[float] | np.ndarray,
    ) -> None:
        self._n = n
        self._factors = factors
        gains = {
            "stiffness": 6,
            "damping_ratio": 6,
            "nullspace_stiffness": n,
            "nullspace_damping_ratio": n,
        }
        targets = {
            "nullspace_configuration": (n, self._factors.nullspace),
            "wrench": (6, self._factors.wrench),
            "position": (3, self._factors.reference),
            "twist": (6, self._factors.reference),
        }
        self._gains = FirstOrderFilter(np.full(sum(gains.values()), self._factors.gains))
        self._targets = FirstOrderFilter(
            np.concatenate([np.full(size, factor) for size, factor in targets.values()])
        )
        self._value: dict[str, np.ndarray] = {}
        self._target: dict[str, np.ndarray] = {}
        self._lay_out(self._gains, gains)
        self._lay_out(self._targets, {name: size for name, (size, _) in targets.items()})
        self._k = self._value["stiffness"]
        self._k_ns = self._value["nullspace_stiffness"]
        self._q_ns = self._value["nullspace_configuration"]
        self._wrench = self._value["wrench"]
        self._position = self._value["position"]
        self._twist = self._value["twist"]
        self._quat = np.array([1.0, 0.0, 0.0, 0.0])
        self._quat_target = self._quat.copy()
        self._quat_moving = False

        self._outer = np.zeros((6, 6))
        self._scale = np.zeros(6)
        self._unit_damping = np.zeros(6)
        self._ns_damping = np.zeros(n)
        self.set_stiffness(stiffness)
        self.set_damping_ratio(damping_ratio)
        self.set_nullspace(stiffness=nullspace_stiffness, damping_ratio=nullspace_damping_ratio)
        self._settle_gains()

    def _lay_out(self, flat: FirstOrderFilter, sizes: dict[str, int]) -> None:
        """Name consecutive views of a filter's value and target vectors."""
        start = 0
        for name, size in sizes.items():
            self._value[name] = flat.value[start : start + size]
            self._target[name] = flat.target[start : start + size]
            start += size

    def _update_derived_gains(self) -> None:
        """Recompute the quantities that depend on the gains only (done while they move)."""
        k, ratio = self._k, self._value["damping_ratio"]
        root = np.sqrt(k)
        np.outer(root, root, out=self._outer)
        np.sqrt(2.0 * ratio * k, out=self._scale)
        np.multiply(2.0 * ratio, root, out=self._unit_damping)
        np.multiply(
            2.0 * self._value["nullspace_damping_ratio"], np.sqrt(self._k_ns), out=self._ns_damping
        )

    def _settle_gains(self) -> None:
        """Put every gain at its target and stop filtering them."""
        self._gains.settle()
        self._gains_moving = False
        self._update_derived_gains()

    @property
    def filters(self) -> FilterFactors:
        """The per-cycle filter factors."""
        return self._factors

    def current(self, name: str) -> np.ndarray:
        """The filtered value now in use of a runtime target (a copy).

        Args:
            name: ``"stiffness"``, ``"damping_ratio"``, ``"nullspace_stiffness"``,
                ``"nullspace_damping_ratio"``, ``"nullspace_configuration"``, ``"wrench"``,
                ``"position"``, ``"twist"`` or ``"quaternion"``.

        Raises:
            OptionError: an unknown name.
        """
        if name == "quaternion":
            return self._quat.copy()
        return self._value[check_choice("name", name, (*self._value, "quaternion"))].copy()

    def target(self, name: str) -> np.ndarray:
        """The target a runtime value approaches (a copy); names as for :meth:`current`."""
        if name == "quaternion":
            return self._quat_target.copy()
        return self._target[check_choice("name", name, (*self._target, "quaternion"))].copy()

    def set_stiffness(self, stiffness: Sequence[float] | np.ndarray) -> None:
        """Set the target stiffness ``K``: N/m along world x, y, z, then N·m/rad about them.

        Raises:
            GainError: not 6 values, or one outside [0, 5000] N/m resp. [0, 300] N·m/rad.
        """
        self._target["stiffness"][:] = check_stiffness(stiffness)
        self._gains_moving = True

    def set_damping_ratio(self, damping_ratio: float | Sequence[float] | np.ndarray) -> None:
        """Set the target damping ratios ``ζ`` (one number or 6, each >= 0).

        Raises:
            GainError: a wrong shape, or a negative, infinite or NaN ratio.
        """
        self._target["damping_ratio"][:] = check_vector("damping_ratio", damping_ratio, 6)
        self._gains_moving = True

    def set_nullspace(
        self,
        *,
        stiffness: float | Sequence[float] | np.ndarray | None = None,
        configuration: Sequence[float] | np.ndarray | None = None,
        damping_ratio: float | Sequence[float] | np.ndarray | None = None,
    ) -> None:
        """Set nullspace targets; ``None`` leaves one unchanged.

        Args:
            stiffness: ``K_ns`` (N·m/rad), one number or one per joint, >= 0.
            configuration: ``q_ns`` (rad), one per joint.
            damping_ratio: ``ζ_ns``, one number or one per joint, >= 0.

        Raises:
            GainError: a stiffness or damping ratio out of range or of the wrong shape.
            TargetError: a configuration of the wrong shape or not finite.
        """
        n = self._n
        if stiffness is not None:
            self._target["nullspace_stiffness"][:] = check_vector(
                "nullspace_stiffness", stiffness, n, unit="N·m/rad"
            )
            self._gains_moving = True
        if damping_ratio is not None:
            self._target["nullspace_damping_ratio"][:] = check_vector(
                "nullspace_damping_ratio", damping_ratio, n
            )
            self._gains_moving = True
        if configuration is not None:
            self._target["nullspace_configuration"][:] = finite_floats(
                "nullspace configuration", configuration, n, "rad"
            )

    def set_reference(
        self,
        position: Sequence[float] | np.ndarray,
        quaternion: Sequence[float] | np.ndarray,
        twist: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        """Set the target reference pose (and optionally its twist) of the controlled frame.

        Args:
            position: world position (m).
            quaternion: world orientation (w, x, y, z); normalised here, either sign accepted.
            twist: reference velocity (m/s, then rad/s; world axes), a feed-forward for the
                damping term ``D(ẋ_ref − ẋ)``; ``None`` for zero.

        Raises:
            TargetError: a wrong shape, a non-finite entry, or a zero quaternion.
        """
        p = finite_floats("reference position", position, 3, "m")
        w, x, y, z = finite_floats("reference quaternion", quaternion, 4, "w, x, y, z")
        norm = math.sqrt(((w * w + x * x) + y * y) + z * z)
        if norm < 1e-9:
            raise TargetError(f"reference quaternion must have a non-zero norm, got {[w, x, y, z]}")
        v = (0.0,) * 6 if twist is None else finite_floats("reference twist", twist, 6)
        self._target["position"][:] = p
        self._quat_target[:] = (w / norm, x / norm, y / norm, z / norm)
        self._quat_moving = True
        self._target["twist"][:] = v

    def set_wrench(self, wrench: Sequence[float] | np.ndarray) -> None:
        """Set the target commanded wrench ``F_cmd`` the TCP exerts on its environment.

        Args:
            wrench: force (N) then torque (N·m), world axes, at the controlled frame's origin.

        Raises:
            TargetError: not 6 finite numbers.
        """
        self._target["wrench"][:] = check_finite("wrench", wrench, 6, unit="N, N·m")
