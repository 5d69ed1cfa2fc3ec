"""Exception classes of the option library and the simulated robot that serves its options."""

from hybrid_env.errors import HybridEnvError


class OptionSpecError(HybridEnvError, ValueError):
    """An unknown option or condition name, or a library for another robot."""
