"""Exceptions of :mod:`optimisation` and the argument checks that raise them.

Every error of the package derives from :class:`OptimisationError`; each module raises the
precise subclass, with a message that names the argument (or the file and field), the value found
and what is accepted.
"""

from __future__ import annotations

import math
import numbers


class OptimisationError(Exception):
    """Base class of every error raised by :mod:`optimisation`."""


class DistributionError(OptimisationError, ValueError):
    """An invalid search distribution: a σ ≤ 0, a covariance that is not positive definite."""


class UpdaterError(OptimisationError, ValueError):
    """An invalid updater hyperparameter (eliteness ≤ 0, a decay outside (0, 1], ...)."""


class WeightShapeError(OptimisationError, ValueError):
    """A weight vector or batch of samples whose shape does not fit the search space."""


class CostError(OptimisationError, ValueError):
    """An invalid cost term (negative weight, radius, bounds) or trajectory given to one."""


class EvaluationError(OptimisationError, RuntimeError):
    """A rollout that could not be evaluated (a failed simulation episode, a dead worker)."""


class SessionError(OptimisationError):
    """A learning-session folder that cannot be resumed: another configuration, corrupt files."""


class ConfigError(OptimisationError, ValueError):
    """An invalid optimisation config; the message names the file, field and what is accepted."""


class ConfigFieldError(ConfigError):
    """A missing or unknown config field, or one of the wrong type."""


class ConfigValueError(ConfigError):
    """A config value out of its range (σ ≤ 0, eliteness ≤ 0, ...)."""


class ConfigShapeError(ConfigError, WeightShapeError):
    """A config entry of the wrong shape (a cost weight that is not a number, a bad point)."""


class UnknownUpdaterError(ConfigError):
    """An updater name that is not known; the message lists the accepted names."""


class UnknownCostError(ConfigError):
    """A cost-term name that is not known; the message lists the accepted names."""


def check_positive(name: str, value: object, error: type[OptimisationError]) -> float:
    """``value`` as a float after checking that it is a finite number > 0.

    Raises:
        error: naming ``name``, the value found and the accepted range.
    """
    number = _number(name, value, error)
    if not math.isfinite(number) or number <= 0.0:
        raise error(f"{name} must be a finite number > 0, got {value!r}")
    return number


def check_non_negative(name: str, value: object, error: type[OptimisationError]) -> float:
    """``value`` as a float after checking that it is a finite number >= 0.

    Raises:
        error: naming ``name``, the value found and the accepted range.
    """
    number = _number(name, value, error)
    if not math.isfinite(number) or number < 0.0:
        raise error(f"{name} must be a finite number >= 0, got {value!r}")
    return number


def check_count(name: str, value: object, error: type[OptimisationError], minimum: int = 1) -> int:
    """``value`` as an int after checking that it is an integer >= ``minimum``.

    Raises:
        error: naming ``name``, the value found and the accepted range.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise error(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _number(name: str, value: object, error: type[OptimisationError]) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise error(f"{name} must be a number, got {type(value).__name__} {value!r}")
    return float(value)
