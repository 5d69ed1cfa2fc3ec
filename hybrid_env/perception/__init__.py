"""What the robot is told about where the block and its slot are (world frame, metres,
quaternions w-x-y-z).

:mod:`hybrid_env.perception.oracle` holds the models' settings and the models that read the
simulator's truth (``exact`` and ``position_only`` with noise and bias);
:mod:`hybrid_env.perception.camera` the models that estimate from a simulated depth camera
(``camera`` and ``camera_pose``).
"""

from hybrid_env.perception.errors import (
    ObjectNotSeenError,
    ObjectOccludedError,
    PerceptionError,
    PerceptionSpecError,
)
from hybrid_env.perception.oracle import (
    CAMERA_MODES,
    IDENTITY_QUAT,
    PERCEPTION_MODES,
    PerceivedPose,
    Perception,
)

__all__ = [
    "CAMERA_MODES",
    "IDENTITY_QUAT",
    "PERCEPTION_MODES",
    "ObjectNotSeenError",
    "ObjectOccludedError",
    "PerceivedPose",
    "Perception",
    "PerceptionError",
    "PerceptionSpecError",
]
