"""Exception classes of the safety controller."""

from __future__ import annotations

from hybrid_env.errors import HybridEnvError


class SafetyError(HybridEnvError):
    """Base class of the safety controller's errors."""


class SafetyConfigError(SafetyError, ValueError):
    """An invalid safety configuration; the message names the file, the field and what is
    accepted."""
