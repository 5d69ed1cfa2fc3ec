"""Exception classes of the control package and the argument checks that raise them.

Every error derives from :class:`ControlError` (itself a :class:`hybrid_env.errors.HybridEnvError`)
and from :class:`ValueError`, so callers may catch either. Each message names the parameter, the
value that was refused and the accepted range or shape.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from hybrid_env.errors import HybridEnvError


class ControlError(HybridEnvError):
    """Base class of every error raised by :mod:`hybrid_env.control`."""


class GainError(ControlError, ValueError):
    """A stiffness, damping ratio, filter factor or limit out of its range or of the wrong shape."""


class TargetError(ControlError, ValueError):
    """A reference (pose, twist, joint configuration or wrench) that is not finite, has the wrong
    shape, or is a quaternion of zero norm."""


class JointStateError(ControlError, ValueError):
    """Joint positions or velocities handed to a controller of the wrong shape or not finite."""


class ControllerModelError(ControlError, ValueError):
    """A Pinocchio model, frame or payload the controller cannot work with."""


class OptionError(ControlError, ValueError):
    """A string option (damping design, nullspace projector) that is not one of its choices."""


def check_vector(
    name: str,
    value: float | Sequence[float] | np.ndarray,
    size: int,
    *,
    lower: float = 0.0,
    upper: float = math.inf,
    lower_open: bool = False,
    allow_inf: bool = False,
    unit: str = "",
    scalar_ok: bool = True,
    error: type[ControlError] = GainError,
) -> np.ndarray:
    """Validate a vector parameter and return it as a fresh float array of shape ``(size,)``.

    Args:
        name: the parameter's name, used in the error message.
        value: a sequence of ``size`` numbers, or one number when ``scalar_ok`` (broadcast).
        size: the required length.
        lower: the smallest accepted value (inclusive unless ``lower_open``).
        upper: the largest accepted value (inclusive).
        lower_open: exclude ``lower`` itself.
        allow_inf: accept ``+inf`` (a limit that is switched off).
        unit: the unit(s), quoted in the message.
        scalar_ok: accept a single number for all entries.
        error: the exception class raised.

    Raises:
        ControlError: of class ``error``, when the shape is wrong, an entry is NaN, or an entry
            lies outside the range.
    """
    bracket = "(" if lower_open else "["
    closing = "]" if allow_inf or math.isfinite(upper) else ")"
    accepted = f"{bracket}{lower:g}, {upper:g}{closing}" + (f" {unit}" if unit else "")
    shape = "one number or " if scalar_ok else ""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise error(f"{name} must be {shape}{size} numbers in {accepted}, got {value!r}") from exc
    scalar = arr.ndim == 0 and scalar_ok
    if scalar:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise error(f"{name} must be {shape}{size} numbers in {accepted}, got shape {arr.shape}")
    below = arr <= lower if lower_open else arr < lower
    above = arr > upper if allow_inf else (arr > upper) | np.isinf(arr)
    bad = np.flatnonzero(np.isnan(arr) | below | above)
    if bad.size:
        i = int(bad[0])
        where = name if scalar or size == 1 else f"{name}[{i}]"
        raise error(f"{where} = {float(arr[i])!r} is outside the accepted range {accepted}")
    return arr


def check_scalar(
    name: str,
    value: float,
    *,
    lower: float = 0.0,
    upper: float = math.inf,
    lower_open: bool = False,
    allow_inf: bool = False,
    unit: str = "",
    error: type[ControlError] = GainError,
) -> float:
    """Validate one number; the arguments are those of :func:`check_vector`."""
    return float(
        check_vector(
            name,
            value,
            1,
            lower=lower,
            upper=upper,
            lower_open=lower_open,
            allow_inf=allow_inf,
            unit=unit,
            error=error,
        )[0]
    )


def check_finite(
    name: str,
    value: Sequence[float] | np.ndarray,
    size: int,
    *,
    unit: str = "",
    error: type[ControlError] = TargetError,
) -> np.ndarray:
    """Validate a vector of ``size`` finite numbers and return it as a fresh float array.

    Raises:
        ControlError: of class ``error``, for a wrong shape or a non-finite entry.
    """
    suffix = f" ({unit})" if unit else ""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise error(f"{name} must be {size} finite numbers{suffix}, got {value!r}") from exc
    if arr.shape != (size,):
        raise error(f"{name} must be {size} finite numbers{suffix}, got shape {arr.shape}")
    if not all(map(math.isfinite, arr.tolist())):
        raise error(f"{name} must be {size} finite numbers{suffix}, got {arr.tolist()}")
    return arr


def finite_floats(
    name: str,
    value: Sequence[float] | np.ndarray,
    size: int,
    unit: str = "",
    error: type[ControlError] = TargetError,
) -> list[float]:
    """:func:`check_finite` as ``size`` Python floats (the same values; a float array of the
    right shape is read without a copy), for the checks a skill makes at every 1 ms step.

    Raises:
        ControlError: of class ``error``, for a wrong shape or a non-finite entry (the message
            of :func:`check_finite`).
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        array = None
    if array is not None and array.shape == (size,):
        floats = array.tolist()
        if all(map(math.isfinite, floats)):
            return floats
    return check_finite(name, value, size, unit=unit, error=error).tolist()


def check_choice(name: str, value: str, choices: Sequence[str]) -> str:
    """Return ``value`` if it is one of ``choices``, else raise :class:`OptionError`."""
    if value not in choices:
        raise OptionError(f"{name} must be one of {', '.join(map(repr, choices))}; got {value!r}")
    return value
