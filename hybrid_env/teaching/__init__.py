"""Simulated kinesthetic teaching: the arm floats in gravity compensation and a hand guides it.

The published system learns its fine skills from kinesthetic demonstrations: the iiwa is put in
gravity-compensation mode and an operator pulls the end-effector along the motion while its pose
is recorded. Here the same happens in the simulator:

- :mod:`~hybrid_env.teaching.recording`: the env's impedance controller hands over to gravity
  compensation, the arm is guided and its TCP pose, joints and gripper command are recorded
  (:func:`teach`); the impedance controller gets the arm back afterwards.
- :mod:`~hybrid_env.teaching.human`: the simulated operator's style (:class:`HumanStyle`,
  :data:`FOCUSED`, :data:`AWKWARD`).
- :mod:`~hybrid_env.teaching.hand_path`: the human-like hand path through waypoints
  (:func:`plan_hand_path`): minimum-jerk segments, hesitations, overshoot, wander, tremor.
- :mod:`~hybrid_env.teaching.hand`: headless, a simulated person's hand
  (:class:`SimulatedHand`) pulls the TCP toward that path with a spring-damper wrench.
- :mod:`~hybrid_env.teaching.scripted`: the demonstrations of the published experiments
  (grasp, place, the whole assembly), recorded by name (:func:`demonstrate`).
- :mod:`~hybrid_env.teaching.poses`: the poses they guide the TCP to (:func:`grasp_pose`,
  :func:`place_pose`) and the via poses of a carry around the robot.
- :mod:`~hybrid_env.teaching.interactive`: with a display, a person drags the arm in the MuJoCo
  viewer (:func:`teach_interactive`).
- :mod:`~hybrid_env.teaching.errors`: the exception classes.

Frames and units: world frame; metres, radians, seconds, newtons; quaternions (w, x, y, z).
"""

from hybrid_env.teaching.errors import (
    DemonstratorError,
    HumanModelError,
    TeachingError,
    TeachingSpecError,
    UnknownDemonstrationError,
)
from hybrid_env.teaching.hand import SimulatedHand
from hybrid_env.teaching.hand_path import HandPath, Waypoint, plan_hand_path
from hybrid_env.teaching.human import AWKWARD, AWKWARD_APPROACH, FOCUSED, HumanStyle
from hybrid_env.teaching.interactive import teach_interactive
from hybrid_env.teaching.poses import grasp_pose, place_pose
from hybrid_env.teaching.recording import (
    DEFAULT_SAMPLE_RATE,
    TeachableArm,
    TeachingResult,
    start_at,
    teach,
)
from hybrid_env.teaching.scripted import (
    KINDS,
    START_CONFIGURATIONS,
    demonstrate,
)

__all__ = [
    "AWKWARD",
    "AWKWARD_APPROACH",
    "DEFAULT_SAMPLE_RATE",
    "FOCUSED",
    "KINDS",
    "START_CONFIGURATIONS",
    "DemonstratorError",
    "HandPath",
    "HumanModelError",
    "HumanStyle",
    "SimulatedHand",
    "TeachableArm",
    "TeachingError",
    "TeachingResult",
    "TeachingSpecError",
    "UnknownDemonstrationError",
    "Waypoint",
    "demonstrate",
    "grasp_pose",
    "place_pose",
    "plan_hand_path",
    "start_at",
    "teach",
    "teach_interactive",
]
