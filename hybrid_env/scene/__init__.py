"""The work cell: a table with the robot, a feeder and an assembly site, as a MuJoCo model.

:func:`build_scene` assembles it with :class:`mujoco.MjSpec` (:mod:`.spec`) from a validated
:class:`SceneConfig` (:mod:`.config`) into a :class:`Scene`, the compiled model and the indices
into it (:mod:`.work_cell`); :mod:`.layout` holds the table's geometry and the poses of blocks
on it.
"""

from hybrid_env.scene.config import SceneConfig
from hybrid_env.scene.layout import (
    MIN_BASE_DISTANCE,
    QUEUE_SPACING,
    TABLE_TOP,
    TABLE_X,
    TABLE_Y,
    slot_pose,
    yaw_quat,
)
from hybrid_env.scene.spec import build_scene
from hybrid_env.scene.work_cell import HOME_Q, ROBOT_PREFIX, Scene

__all__ = [
    "HOME_Q",
    "MIN_BASE_DISTANCE",
    "QUEUE_SPACING",
    "ROBOT_PREFIX",
    "TABLE_TOP",
    "TABLE_X",
    "TABLE_Y",
    "Scene",
    "SceneConfig",
    "build_scene",
    "slot_pose",
    "yaw_quat",
]
