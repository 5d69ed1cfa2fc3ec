"""The errors of :mod:`hybrid_env.perception`."""

from __future__ import annotations

from hybrid_env.errors import HybridEnvError


class PerceptionError(HybridEnvError):
    """Base class of the perception errors."""


class PerceptionSpecError(PerceptionError, ValueError):
    """Invalid perception parameters."""


class ObjectNotSeenError(PerceptionError, RuntimeError):
    """The perception could not find the object it was asked for; the message says why
    (occluded, out of view, too few valid depth pixels, ...)."""


class ObjectOccludedError(ObjectNotSeenError):
    """The object is hidden (under the arm, partly out of view) where it is expected: it may
    still be there."""
