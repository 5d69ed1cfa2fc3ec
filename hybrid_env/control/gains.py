"""Cartesian stiffness of the impedance controller: its accepted range, its default, its check."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hybrid_env.control.errors import GainError, check_vector

MAX_TRANSLATIONAL_STIFFNESS = 5000.0
"""Largest accepted translational stiffness (N/m), the LBR iiwa's Cartesian impedance range."""
MAX_ROTATIONAL_STIFFNESS = 300.0
"""Largest accepted rotational stiffness (N·m/rad), the LBR iiwa's Cartesian impedance range."""
CONTROLLER_DEFAULT_STIFFNESS = (1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0)
"""Default stiffness of :class:`~hybrid_env.control.CartesianImpedanceController`: N/m along
world x, y, z, then N·m/rad about world x, y, z."""


def check_stiffness(stiffness: Sequence[float] | np.ndarray) -> np.ndarray:
    """``stiffness`` as a (6,) array if it is a valid Cartesian stiffness.

    Args:
        stiffness: N/m along world x, y, z in [0, :data:`MAX_TRANSLATIONAL_STIFFNESS`], then
            N·m/rad about world x, y, z in [0, :data:`MAX_ROTATIONAL_STIFFNESS`].

    Raises:
        GainError: not 6 values, or one outside its range.
    """
    accepted = (
        "stiffness must be 6 numbers: N/m in [0, 5000] along world x, y, z, then N·m/rad in "
        "[0, 300] about world x, y, z"
    )
    try:
        k = np.array(stiffness, dtype=float)
    except (TypeError, ValueError) as exc:
        raise GainError(f"{accepted}; got {stiffness!r}") from exc
    if k.shape != (6,):
        raise GainError(f"{accepted}; got shape {k.shape}")
    check_vector(
        "translational stiffness",
        k[:3],
        3,
        upper=MAX_TRANSLATIONAL_STIFFNESS,
        unit="N/m",
        scalar_ok=False,
    )
    check_vector(
        "rotational stiffness",
        k[3:],
        3,
        upper=MAX_ROTATIONAL_STIFFNESS,
        unit="N·m/rad",
        scalar_ok=False,
    )
    return k
