"""A sampled reference for the Cartesian impedance controller, one sample per 1 ms step.

A skill that knows its reference ahead (the reach: the forward kinematics of its timed path)
hands the samples over at once, so that the low-level env can run the steps that follow them
in one compiled call (:meth:`hybrid_env.envs.assembly.IiwaBlockAssemblyEnv.follow_reference`)
instead of one ``set_reference`` and one ``physics_step`` per millisecond.

Frames and units: world frame; metres, radians, m/s and rad/s; quaternions (w, x, y, z).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybrid_env.control.errors import TargetError


@dataclass(frozen=True)
class ReferenceStream:
    """Reference samples: sample ``k`` is the TCP pose and twist, and the nullspace
    configuration, for one physics step.

    Attributes:
        positions: (T, 3) TCP positions (m).
        quaternions: (T, 4) TCP orientations (w, x, y, z).
        twists: (T, 6) TCP twists (m/s, then rad/s; world axes).
        nullspace: (T, n) nullspace configurations (rad).

    Raises:
        TargetError: arrays of other shapes or lengths (they are copied to C-contiguous
            float64 arrays).
    """

    positions: np.ndarray
    quaternions: np.ndarray
    twists: np.ndarray
    nullspace: np.ndarray

    def __post_init__(self) -> None:
        widths = {"positions": 3, "quaternions": 4, "twists": 6, "nullspace": None}
        length = None
        for name, width in widths.items():
            array = np.ascontiguousarray(getattr(self, name), dtype=float)
            if array.ndim != 2 or (width is not None and array.shape[1] != width):
                expected = f"(T, {width})" if width is not None else "(T, n)"
                raise TargetError(f"{name} must have shape {expected}, got {array.shape}")
            if length is not None and len(array) != length:
                raise TargetError(
                    f"{name} has {len(array)} samples, the positions {length}: one per step"
                )
            length = len(array)
            object.__setattr__(self, name, array)

    def __len__(self) -> int:
        """The number of samples."""
        return len(self.positions)

    @property
    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The positions, quaternions, twists and nullspace configurations, in that order."""
        return self.positions, self.quaternions, self.twists, self.nullspace
