"""Physical evaluation: every sample runs as a grasp in the simulated work cell.

The only part of :mod:`optimisation` that imports :mod:`hybrid_env`: every module that needs the
simulator is in this package, and :mod:`optimisation` itself does not import it.

- :mod:`~optimisation.physical.task`: :class:`GraspTask`, the settings of a grasp episode;
- :mod:`~optimisation.physical.work_cell`: the work cell's robot, the stored start configuration
  and a synthetic grasp demonstration;
- :mod:`~optimisation.physical.episode`: one grasp episode (:func:`run_episode`);
- :mod:`~optimisation.physical.evaluator`: :class:`PhysicalEvaluator`, the physical mode
  (episodes in worker processes -> costs), and :func:`measure`.

This package re-exports their public names.
"""

from optimisation.physical.episode import (
    ENV_ID,
    HOLD_TIME,
    SUCCESS_FRACTION,
    EpisodeResult,
    run_episode,
)
from optimisation.physical.evaluator import GraspMeasurement, PhysicalEvaluator, measure
from optimisation.physical.task import GraspTask
from optimisation.physical.work_cell import (
    start_configuration,
    synthetic_grasp_demonstration,
    work_cell_robot,
)

__all__ = [
    "ENV_ID",
    "HOLD_TIME",
    "SUCCESS_FRACTION",
    "EpisodeResult",
    "GraspMeasurement",
    "GraspTask",
    "PhysicalEvaluator",
    "measure",
    "run_episode",
    "start_configuration",
    "synthetic_grasp_demonstration",
    "work_cell_robot",
]
