"""The safety controller beside the motion controller: limits, an external-torque observer and
stop reactions (see :mod:`hybrid_env.safety.controller`)."""

from hybrid_env.safety.config import PROFILES, SafetyFile, load_safety, profile_path
from hybrid_env.safety.controller import SafetyController
from hybrid_env.safety.errors import SafetyConfigError, SafetyError
from hybrid_env.safety.observer import MomentumObserver
from hybrid_env.safety.stops import SafetyStop

__all__ = [
    "PROFILES",
    "MomentumObserver",
    "SafetyConfigError",
    "SafetyController",
    "SafetyError",
    "SafetyFile",
    "SafetyStop",
    "load_safety",
    "profile_path",
]
