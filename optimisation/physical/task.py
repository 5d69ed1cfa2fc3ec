"""The settings of a physical grasp episode (see :mod:`optimisation.physical.episode`).

Units: metres and seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from hybrid_env.resources import config_path
from optimisation.errors import EvaluationError, check_count, check_non_negative, check_positive

CONFIG_DIR = config_path("configurations")


@dataclass(frozen=True)
class GraspTask:
    """The physical grasp episode (see the module docstring).

    Attributes:
        robot: ``"iiwa14"`` or ``"iiwa7"``.
        block_seed: the block patch.
        pick_offset: the feeder moves by up to ± this in x and y (m), drawn from the episode seed.
        configuration: the stored start configuration.
        configurations_file: the robot's configuration store; None:
            ``configs/configurations/<robot>.yaml``.
        close_time: time (s) the gripper closes with the TCP held.
        lift: lift height (m).
        lift_time: duration (s) of the lift.
        dt: sampling step (s) of the TCP path handed to the costs.

    Raises:
        EvaluationError: a value out of range.
    """

    robot: str = "iiwa14"
    block_seed: int = 0
    pick_offset: float = 0.0
    configuration: str = "grasp"
    configurations_file: Path | None = None
    close_time: float = 0.6
    lift: float = 0.1
    lift_time: float = 1.0
    dt: float = 0.01

    def __post_init__(self) -> None:
        check_count("block_seed", self.block_seed, EvaluationError, minimum=0)
        check_non_negative("pick_offset", self.pick_offset, EvaluationError)
        for name in ("close_time", "lift", "lift_time", "dt"):
            check_positive(name, getattr(self, name), EvaluationError)

    @property
    def store_path(self) -> Path:
        """The configuration file."""
        return self.configurations_file or CONFIG_DIR / f"{self.robot}.yaml"
