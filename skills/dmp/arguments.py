"""Argument checks of the Cartesian DMP: the weight layout, poses and the formulation.

Every check raises :class:`~skills.dmp.canonical.DMPError` naming the argument and what is
accepted. Positions are in metres, attitudes unit quaternions w-x-y-z, both in the world frame.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from skills import spatial as quat
from skills.dmp.canonical import DMPError, check_array, check_unit_quaternions
from skills.dmp.position import Formulation

FloatArray = NDArray[np.float64]

N_DIMS = 6
"""Dimensions of the forcing term: x, y, z (m) and the rotation vector rx, ry, rz (rad)."""


def check_position(name: str, value: ArrayLike) -> FloatArray:
    """``value`` as a finite position (3,), m, world frame (a float64 copy)."""
    return check_array(name, value, (3,), "m, world frame")


def check_quaternion(name: str, value: ArrayLike) -> FloatArray:
    """``value`` as a unit quaternion (4,), w-x-y-z, renormalised (a float64 copy)."""
    array = check_array(name, value, (4,), "w, x, y, z")
    check_unit_quaternions(name, array)
    return quat.normalise(array)


def weight_array(value: ArrayLike) -> FloatArray:
    """``value`` as a float array of any shape (not copied when it already is one)."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DMPError(f"weights must be numeric, got {type(value).__name__}") from exc


def check_formulation(value: Formulation | str) -> Formulation:
    """``value`` as a :class:`~skills.dmp.position.Formulation` (a member or its value)."""
    try:
        return Formulation(value)
    except ValueError as exc:
        accepted = ", ".join(repr(f.value) for f in Formulation)
        raise DMPError(f"formulation must be one of {accepted}, got {value!r}") from exc
