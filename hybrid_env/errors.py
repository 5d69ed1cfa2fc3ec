"""Exception classes of the simulator side.

Every error raised on bad input derives from :class:`HybridEnvError` and from the matching
built-in class (``ValueError`` for a bad value), so callers may catch either.
"""


class HybridEnvError(Exception):
    """Base class of every error raised by :mod:`hybrid_env`."""


class UnknownRobotError(HybridEnvError, ValueError):
    """A robot name that is not one of the supported models."""


class BlockSpecError(HybridEnvError, ValueError):
    """Invalid parameters for the Voronoi block patch (seed, count, sizes)."""


class SceneSpecError(HybridEnvError, ValueError):
    """Invalid parameters for the work cell (positions, block count, robot)."""


class ModelFileError(HybridEnvError, ValueError):
    """A robot model file lacks an element the project relies on."""


class UnknownBlockError(HybridEnvError, ValueError):
    """A block index that is not one of the scene's placed blocks."""
