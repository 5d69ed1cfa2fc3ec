"""The options of the work cell: reach, fine, gripper, straight moves and reach-to-pose.

A behaviour tree or an option policy acts through options (:mod:`skills.options`): skills that
start, step at the library's tick and end in success or failure. This package serves them in
simulation. :class:`SimulatedRobot` implements :class:`skills.options.OptionProvider` on a
low-level env (:class:`~hybrid_env.envs.assembly.IiwaBlockAssemblyEnv`): options by name
(``reach(<configuration>)``, ``fine(<skill>)``, ``gripper(open|close)``, ``move(up)``,
``retreat(up)``, ``reach_pose(block|slot)``, ``approach(block|slot)``) and the conditions
``block_grasped`` and ``block_in_slot``, every option stepping the same 1 kHz
impedance-controlled physics.

Modules:

- :mod:`~hybrid_env.options.library`: the option library of a robot (configurations, fine
  skills, planner, tick, reference block) and its file format, ``configs/options/<robot>.yaml``.
- :mod:`~hybrid_env.options.goals`: fine goals carried over from the demonstrated block to the
  current one, and the target poses of the planning-only strategy.
- :mod:`~hybrid_env.options.configurations`: stored configurations turned to each block's grasp.
- :mod:`~hybrid_env.options.conditions`: what the initiation conditions read, and their
  thresholds.
- :mod:`~hybrid_env.options.contact`: contacts felt through the momentum observer, and the
  library's contact settings; :mod:`~hybrid_env.options.search`: the place's spiral search;
  :mod:`~hybrid_env.options.retreat`: ``retreat(up)``.
- :mod:`~hybrid_env.options.base`, :mod:`~hybrid_env.options.reach`,
  :mod:`~hybrid_env.options.fine`, :mod:`~hybrid_env.options.gripper`,
  :mod:`~hybrid_env.options.move`: the option kinds.
- :mod:`~hybrid_env.options.robot`: the simulated robot that serves them.
- :mod:`~hybrid_env.options.log`: the TCP path of a run.

Frames and units: world frame; metres, radians, seconds; quaternions (w, x, y, z).
"""

from hybrid_env.options.base import SimulatedOption
from hybrid_env.options.contact import ContactSettings
from hybrid_env.options.errors import OptionSpecError
from hybrid_env.options.fine import FineOption
from hybrid_env.options.gripper import GripperOption, Operator
from hybrid_env.options.library import (
    FineSkill,
    OptionLibrary,
    ReferenceBlock,
    default_library_path,
)
from hybrid_env.options.log import TrajectoryLog
from hybrid_env.options.move import MoveOption
from hybrid_env.options.reach import ReachOption
from hybrid_env.options.retreat import RetreatOption
from hybrid_env.options.robot import SimulatedRobot

__all__ = [
    "ContactSettings",
    "FineOption",
    "FineSkill",
    "GripperOption",
    "MoveOption",
    "Operator",
    "OptionLibrary",
    "OptionSpecError",
    "ReachOption",
    "ReferenceBlock",
    "RetreatOption",
    "SimulatedOption",
    "SimulatedRobot",
    "TrajectoryLog",
    "default_library_path",
]
