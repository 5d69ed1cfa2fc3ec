r"""The collision checker's model: which geom pairs are tested, and the clearance margin.

What may touch what:

======================================  =====================================================
pair                                    invalid when its signed distance :math:`d` (m) is
======================================  =====================================================
moving geom vs environment geom         :math:`d < \text{margin}`
moving geom vs moving geom (self)       :math:`d < 0`: must merely not penetrate
environment vs environment              never (blocks resting on the table, in their slots)
held block vs gripper fingers and pads  never (they hold it)
======================================  =====================================================

The *moving* geoms are the arm's links, the gripper and, while one is held, the held block.
The *environment* is every other geom that collides in the scene: the table, the pedestal,
the floor, the fixed Voronoi cells of the assembly site and the blocks that are not held. The
feeder tray and the assembly base plate are visual plates flush with the table top (0.5 mm
above it) without collision geometry, so the table stands for them. Adjacent links never
collide: MuJoCo filters parent-child bodies and the MJCF excludes link0–link1.

How the table above is realised, so that a check is one ``mj_collision`` call and a count:

- Collision bitmasks (``contype``/``conaffinity``) in the checker's model copy: environment
  geoms ``1/0`` (so environment pairs are never even tested), arm and gripper ``2/7``, the
  gripper's fingers and pads ``2/3``, a held block ``4/1``. A pair is tested when one geom's
  contype meets the other's conaffinity, which gives exactly the pairs of the table.
- The margin as MuJoCo geom margins on the **environment** geoms. MuJoCo reports a pair closer
  than the larger margin of its two geoms, so moving/environment pairs are reported below
  ``margin`` and self pairs (both margins 0) only when they penetrate; broad and mid phase still
  discard far pairs. The margins are written only when a call asks for a different margin than
  the previous one (a planning query asks for the same one thousands of times). The alternative,
  ``mj_geomDistance`` for each of the about 200 moving/environment pairs, costs about 0.6 µs per
  pair: over 100 µs per check instead of about 6 µs.
- After every change of those geom values the per-body aggregates that MuJoCo's broad and mid
  phase filter with (``body_contype``, ``body_conaffinity``: the OR of the body's geoms;
  ``body_margin``: their largest ``margin + gap``) are recomputed. The compiler derives them
  once; left stale, a run-time geom margin is silently ignored wherever the mid phase prunes a
  multi-geom body (the world, the gripper) first.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from hybrid_env.robot import GRIPPER_PREFIX
from hybrid_env.scene import ROBOT_PREFIX

_ENVIRONMENT_BIT, _ARM_BIT, _HELD_BIT = 1, 2, 4
HOLDING_GEOMS: tuple[str, ...] = tuple(
    ROBOT_PREFIX + GRIPPER_PREFIX + name
    for name in (
        "static_finger_a",
        "static_finger_b",
        "static_pad_a",
        "static_pad_b",
        "movable_finger",
        "movable_pad",
    )
)
"""The gripper geoms that touch a held block by design; exempt from checks against it."""


class CheckerModel:
    """A copy of a scene's model whose collision bits and margins realise the table above.

    Args:
        model: the scene's compiled model (copied; the copy's collision values differ from the
            simulation's, which they must not disturb).
        robot_geoms: geom ids of the arm and the gripper.

    Attributes:
        model: the copy.
        environment: mask of the geoms that get the margin: colliding, neither arm nor held block.
        moving: mask of the moving geoms: arm, gripper and a held block.
        margin: the margin (m) now written on the environment geoms.
    """

    def __init__(self, model: mujoco.MjModel, robot_geoms: np.ndarray) -> None:
        self.model = copy.copy(model)
        model = self.model
        collides = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
        robot = np.zeros(model.ngeom, dtype=bool)
        robot[robot_geoms] = True
        holding = [model.geom(name).id for name in HOLDING_GEOMS]
        self.environment = collides & ~robot
        self.moving = robot
        model.geom_contype[self.environment] = _ENVIRONMENT_BIT
        model.geom_conaffinity[self.environment] = 0
        model.geom_contype[robot] = _ARM_BIT
        model.geom_conaffinity[robot] = _ENVIRONMENT_BIT | _ARM_BIT | _HELD_BIT
        model.geom_conaffinity[holding] = _ENVIRONMENT_BIT | _ARM_BIT
        model.geom_margin[:] = 0.0
        self.margin = 0.0
        self.refresh_bodies()

    def set_margin(self, margin: float) -> None:
        """Write ``margin`` (m) on every environment geom."""
        self.model.geom_margin[self.environment] = margin
        self.margin = margin
        self.refresh_bodies()

    def set_held(self, geom: int, *, held: bool) -> None:
        """Make a block's geom moving (held) or part of the environment."""
        model = self.model
        model.geom_contype[geom] = _HELD_BIT if held else _ENVIRONMENT_BIT
        model.geom_conaffinity[geom] = _ENVIRONMENT_BIT if held else 0
        model.geom_margin[geom] = 0.0 if held else self.margin
        self.environment[geom] = not held
        self.moving[geom] = held
        self.refresh_bodies()

    def refresh_bodies(self) -> None:
        """Recompute the per-body aggregates that MuJoCo's broad and mid phase filter with.

        The compiler stores, per body, the OR of its geoms' ``contype`` and ``conaffinity`` and
        the largest ``margin + gap``; changing geom values at run time leaves them stale (a
        geom margin would then be ignored wherever the mid phase prunes first).
        """
        model = self.model
        bodies = model.geom_bodyid
        model.body_contype[:] = 0
        model.body_conaffinity[:] = 0
        model.body_margin[:] = 0.0
        np.bitwise_or.at(model.body_contype, bodies, model.geom_contype)
        np.bitwise_or.at(model.body_conaffinity, bodies, model.geom_conaffinity)
        np.maximum.at(model.body_margin, bodies, model.geom_margin + model.geom_gap)

    def copy_poses(self, source: mujoco.MjModel) -> None:
        """Copy the body and geom poses of ``source`` (the scene's model after a layout move)."""
        target = self.model
        for name in ("body_pos", "body_quat", "geom_pos", "geom_quat"):
            getattr(target, name)[:] = getattr(source, name)

    def geom_name(self, geom: int) -> str:
        """The geom's name, or ``<body>/geom<id>`` for an unnamed one."""
        model = self.model
        name = model.geom(geom).name
        return name or f"{model.body(model.geom_bodyid[geom]).name or 'world'}/geom{geom}"
