"""Exception classes of simulated kinesthetic teaching.

Invalid arguments raise a :class:`DemonstratorError` (also a ``ValueError``): an unknown
demonstration kind, bad operator parameters or bad teaching arguments. A demonstration whose
physics went wrong raises :class:`TeachingError` (also a ``RuntimeError``). Asking for
interactive teaching where no window can be opened raises
:class:`hybrid_env.display.NoDisplayError`. All derive from
:class:`hybrid_env.errors.HybridEnvError`.
"""

from hybrid_env.errors import HybridEnvError


class DemonstratorError(HybridEnvError, ValueError):
    """Base class of the invalid-argument errors of simulated teaching."""


class UnknownDemonstrationError(DemonstratorError):
    """A demonstration kind that is not one of :data:`KINDS`."""


class HumanModelError(DemonstratorError):
    """Invalid parameters of the simulated operator (style, hand or waypoints)."""


class TeachingSpecError(DemonstratorError):
    """Invalid teaching arguments: a sample rate or a hand path that does not fit the model."""


class TeachingError(HybridEnvError, RuntimeError):
    """The simulated demonstration failed: the simulation became unstable or the arm stopped
    following the hand."""
