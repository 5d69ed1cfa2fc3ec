"""The parameters of the work cell, validated when a :class:`SceneConfig` is made."""

from __future__ import annotations

import math
from dataclasses import dataclass

from hybrid_env.errors import SceneSpecError
from hybrid_env.robot import check_robot_name
from hybrid_env.robot_model import IDEAL, RobotModel
from hybrid_env.scene.layout import check_on_table
from hybrid_env.scene.person import PersonObstacle


@dataclass(frozen=True)
class SceneConfig:
    """Parameters of the work cell.

    Attributes:
        robot: ``"iiwa14"`` or ``"iiwa7"``.
        n_blocks: how many blocks the robot places (see :func:`hybrid_env.blocks.make_patch`).
        block_seed: seed of the Voronoi patch (non-negative integer).
        feeder_position: (x, y) of the feeder centre on the table (m, world).
        assembly_position: (x, y) of the patch centre on the table (m, world).
        feeder_yaw: yaw (rad) of the blocks lying in the feeder.
        assembly_yaw: yaw (rad) of the patch; every target pose has this yaw.
        obstacle: a fixed obstacle standing for a person's body region, or None (none).
        robot_model: how the simulated robot differs from its controller's model (friction,
            payload; see :mod:`hybrid_env.robot_model`).
    """

    robot: str = "iiwa14"
    n_blocks: int = 1
    block_seed: int = 0
    feeder_position: tuple[float, float] = (0.0, -0.6)
    assembly_position: tuple[float, float] = (0.0, 0.6)
    feeder_yaw: float = -1.0
    assembly_yaw: float = 0.0
    obstacle: PersonObstacle | None = None
    robot_model: RobotModel = IDEAL

    def __post_init__(self) -> None:
        check_robot_name(self.robot)
        for name in ("feeder_position", "assembly_position"):
            check_on_table(name, getattr(self, name))
        for name in ("feeder_yaw", "assembly_yaw"):
            if not math.isfinite(getattr(self, name)):
                raise SceneSpecError(f"{name} must be a finite angle in radians")
        if self.obstacle is not None and not isinstance(self.obstacle, PersonObstacle):
            raise SceneSpecError(
                f"obstacle must be a PersonObstacle or None, got {type(self.obstacle).__name__}"
            )
