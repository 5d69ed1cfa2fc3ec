"""Fault injection: the safety controller, the reference guard and the contact figures under
faults, each scenario on both robots, seeded.

Scenarios (:mod:`benchmarks.safety.scenarios`):

- ``dmp_only_seed1``: the DMP-only episode of issue 16 (uniform ±16 cm, position-only
  perception, seed 1), whose grasp descent once pressed into the table until link 7 struck
  link 5 at 10 979 N;
- ``obstacle_in_reach``: a person's forearm (``lower_arm_and_wrist``, a capsule) in the
  reach(grasp) path of a hybrid episode, unknown to the planner;
- ``elbow_push``: 50 N on link 4 for 1 s while the arm holds its pose;
- ``unknown_payload``: 3 kg at the TCP, unknown to the controller, through a hybrid episode;
- ``goal_below_table``: a hybrid episode whose fine goals lie 10 cm below the table top;
- ``extreme_actions``: 300 low-level env steps of actions at the bounds (alternating, then
  seeded random);
- ``realistic_hybrid``: hybrid episodes of the realistic robot (env ``robot_model``), 3 seeds.

Per scenario and robot (:mod:`benchmarks.safety.probe`, the simulator's truth, which the robot
never sees): the peak joint speed ÷ its limit (largest over the joints), the peak robot
contact force per category (environment, block, person, self) and how long the
robot–environment force stayed above 150 N, the robot–person force beside the ISO/TS 15066
limits of its body region (transient within 0.5 s of the first contact, quasi-static later),
the largest external-torque estimate ÷ its collision threshold, whether the robot stopped
(``safety``: the safety controller, with its reason; ``option``: the tree failed, e.g. on the
reference guard, with its reason), the time from the fault's onset (first contact of its kind,
or the push) to the stop (ms), and success where the scenario is an assembly. An episode whose
tree fails is watched 1 s longer (the quasi-static phase).

Episodes run in fresh worker processes (:mod:`hybrid_env.execution`: ``--workers``, and
``--backend ray [--address HOST:PORT]``); Ctrl-C
stops the run cleanly. Outputs: ``OUT.json`` and the table ``OUT.md``; the table is printed.
``--quick`` runs the iiwa 14 only and one seed of ``realistic_hybrid``.

Usage: ``python -m benchmarks.safety [--quick] --json OUT.json [--robots iiwa14,iiwa7]
[--scenarios dmp_only_seed1,...] [--seed N] [--workers N] [--backend pool|ray]
[--address HOST:PORT]``
"""

from benchmarks.safety.cli import main

__all__ = ["main"]
