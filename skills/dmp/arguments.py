"""Argument checks of the Cartesian DMP: the weight layout, poses and the formulation.

Every check raises :class:`~skills.dmp.canonical.DMPError` naming the argument and what is
accepted. Positions are in metres, attitudes unit quaternions w-x-y-z, both in the world frame.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from skills import spatial as quat
from skills.dmp.canonical import DMPError, check_array, check_unit_quaternions
from skills.dmp.position import Formulation

FloatArray = NDArray[np.float64]

N_DIMS = 6
"""Dimensions of the forcing term: x, y, z (m) and the rotation vector rx, ry, rz (rad)."""

UNIT_TOLERANCE = 1e-6
"""How far from 1 a given quaternion's norm may be before it is refused."""


def check_position(name: str, value: ArrayLike) -> FloatArray:
    """``value`` as a finite position (3,), m, world frame (a float64 copy)."""
    return check_array(name, value, (3,), "m, world frame")


def check_quaternion(name: str, value: ArrayLike) -> FloatArray:
    """``value`` as a unit quaternion (4,), w-x-y-z, renormalised (a float64 copy)."""
    array = check_array(name, value, (4,), "w, x, y, z")
    check_unit_quaternions(name, array, UNIT_TOLERANCE)
    return quat.normalise(array)


def position_floats(name: str, value: ArrayLike) -> tuple[float, float, float]:
    """:func:`check_position` as three Python floats (m), for the 1 kHz online step."""
    if isinstance(value, np.ndarray) and value.shape == (3,) and value.dtype == np.float64:
        x, y, z = value.tolist()
        if math.isfinite(x) and math.isfinite(y) and math.isfinite(z):
            return x, y, z
    x, y, z = check_position(name, value).tolist()
    return x, y, z


def quaternion_floats(name: str, value: ArrayLike) -> quat.QuaternionTuple:
    """:func:`check_quaternion` as four Python floats (w-x-y-z), the same operations in the
    same order as its array code (the tolerance check sums ``w² + x² + y² + z²`` in turn, the
    renormalisation ``(w² + y²) + (x² + z²)`` as numpy's ``einsum`` does): the same values."""
    if isinstance(value, np.ndarray) and value.shape == (4,) and value.dtype == np.float64:
        w, x, y, z = value.tolist()
        if all(map(math.isfinite, (w, x, y, z))):
            if abs(math.sqrt(((w * w + x * x) + y * y) + z * z) - 1.0) > UNIT_TOLERANCE:
                check_unit_quaternions(name, value, UNIT_TOLERANCE)
            norm = math.sqrt((w * w + y * y) + (x * x + z * z))
            return w / norm, x / norm, y / norm, z / norm
    w, x, y, z = check_quaternion(name, value).tolist()
    return w, x, y, z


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
