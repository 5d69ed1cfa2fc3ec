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


class TrainingConfigError(HybridEnvError, ValueError):
    """An invalid training config; the message names the file, the field and what is accepted."""


class UnknownAlgorithmError(TrainingConfigError):
    """An algorithm name that is not known; the message lists the accepted ones."""


class UnknownEnvError(TrainingConfigError):
    """An env id that is not one of the work cell's envs."""


class UnknownEnvKwargError(TrainingConfigError):
    """An env argument that the env's constructor does not take."""


class UnknownHyperparameterError(TrainingConfigError):
    """A hyperparameter or policy argument that the algorithm does not take."""


class BudgetError(TrainingConfigError):
    """A budget that is not a positive number of env steps or seconds."""


class IncompatibleConfigError(TrainingConfigError):
    """Settings that cannot work together (HER without a goal env, SAC on discrete options)."""
