"""Black-box and gradient-based policy search over DMP weights, written in torch.

Layers: this package imports :mod:`skills` (the DMPs) and, only in :mod:`optimisation.physical`
(the adapter that scores rollouts as episodes in the simulated work cell), :mod:`hybrid_env`;
neither that package nor :mod:`optimisation.plots` (matplotlib) is imported here.

- :mod:`~optimisation.distributions`: Gaussian search distributions (isotropic or full).
- :mod:`~optimisation.updaters`: PI-BB, CEM, CMA-ES, PoWER; covariance decay and adaptation.
- :mod:`~optimisation.gradient`: Adam on the weights through the differentiable DMP.
- :mod:`~optimisation.costs`: composable, weighted cost terms of rollouts.
- :mod:`~optimisation.evaluation`: the kinematic mode (batched DMP rollouts -> costs).
- :mod:`~optimisation.loop`: the update loop in memory.
- :mod:`~optimisation.records`: the record of one update and the learning curve.
- :mod:`~optimisation.session`: the update loop resumable from a folder, whose format is
  :mod:`~optimisation.session_files`.
- :mod:`~optimisation.config`: the YAML config of a run, validated before anything runs.
- :mod:`~optimisation.errors`: :class:`OptimisationError` and its precise subclasses.
"""

from optimisation.costs import (
    Acceleration,
    CompositeCost,
    CostBreakdown,
    Deviation,
    GoalError,
    Jerk,
    JointLimitMargin,
    Trajectory,
    ViaPoint,
    WorkspaceBounds,
)
from optimisation.distributions import GaussianDistribution, SigmaBounds
from optimisation.errors import OptimisationError
from optimisation.evaluation import (
    CartesianRollout,
    Evaluation,
    KinematicEvaluator,
    PositionRollout,
    WeightLayout,
    forcing_sigma_scale,
)
from optimisation.gradient import Adam
from optimisation.loop import optimise
from optimisation.records import UpdateRecord, learning_curve
from optimisation.session import LearningSession
from optimisation.updaters import CEM, CMAES, PIBB, CovarianceRule, PoWER, Updater, pibb_weights

__all__ = [
    "CEM",
    "CMAES",
    "PIBB",
    "Acceleration",
    "Adam",
    "CartesianRollout",
    "CompositeCost",
    "CostBreakdown",
    "CovarianceRule",
    "Deviation",
    "Evaluation",
    "GaussianDistribution",
    "GoalError",
    "Jerk",
    "JointLimitMargin",
    "KinematicEvaluator",
    "LearningSession",
    "OptimisationError",
    "PoWER",
    "PositionRollout",
    "SigmaBounds",
    "Trajectory",
    "UpdateRecord",
    "Updater",
    "ViaPoint",
    "WeightLayout",
    "WorkspaceBounds",
    "forcing_sigma_scale",
    "learning_curve",
    "optimise",
    "pibb_weights",
]
