"""Robot contacts by what the robot touches, and their peak normal force.

Every contact with an arm or gripper geom on one side falls into one category
(:data:`CONTACT_CATEGORIES`), by the geom on the other side:

- ``environment``: the table, the pedestal, the floor, the fixed cells of the assembly site,
  any other fixed geom that collides;
- ``block``: a block the robot places (held between the pads, pushed, or struck);
- ``person``: the obstacle standing for a person's body region (:mod:`.person`);
- ``self``: another arm or gripper geom.

Contacts between two geoms that are not the robot's (a block on the table) are not counted.
This is the simulator's truth: it measures an episode, the robot never sees it.

Units: N. The normal force of a contact is its first constraint row, ``efc_force`` at its
``efc_address`` (exact with the work cell's elliptic friction cones).
"""

from __future__ import annotations

import mujoco
import numpy as np

from hybrid_env.scene.person import PERSON_PREFIX
from hybrid_env.scene.work_cell import Scene

CONTACT_CATEGORIES: tuple[str, ...] = ("environment", "block", "person", "self")
"""What a robot contact touches, in the order of :meth:`ContactCategories.peak_forces`."""
_ENVIRONMENT, _BLOCK, _PERSON, _SELF = range(len(CONTACT_CATEGORIES))


def peak_force_key(category: str) -> str:
    """The name of a category's peak force in info dicts and episode records:
    ``peak_force_<category>`` (N)."""
    return f"peak_force_{category}"


PEAK_FORCE_KEYS: tuple[str, ...] = tuple(peak_force_key(c) for c in CONTACT_CATEGORIES)
"""``peak_force_environment``, ``peak_force_block``, ``peak_force_person``,
``peak_force_self``: the peak robot contact normal force (N) per category."""


def named_forces(forces: np.ndarray) -> dict[str, float]:
    """The per-category forces (N, :data:`CONTACT_CATEGORIES` order) keyed by
    :data:`PEAK_FORCE_KEYS`."""
    return {key: float(f) for key, f in zip(PEAK_FORCE_KEYS, forces, strict=True)}


def forces_text(forces: dict[str, float]) -> str:
    """Per-category forces keyed ``peak_force_<category>`` (N) as one line of text, e.g.
    ``environment 12, block 25, person 0, self 0``."""
    return ", ".join(f"{c} {forces[peak_force_key(c)]:.0f}" for c in CONTACT_CATEGORIES)


class ContactCategories:
    """The category of every geom of a scene as a robot's contact partner.

    Args:
        scene: the work cell.
    """

    def __init__(self, scene: Scene) -> None:
        model = scene.model
        self._robot = np.zeros(model.ngeom, dtype=bool)
        self._robot[scene.robot_geoms] = True
        self._category = np.full(model.ngeom, _ENVIRONMENT)
        self._category[scene.block_geoms] = _BLOCK
        person = [g for g in range(model.ngeom) if model.geom(g).name.startswith(PERSON_PREFIX)]
        self._category[person] = _PERSON
        self._category[scene.robot_geoms] = _SELF

    @property
    def robot(self) -> np.ndarray:
        """Whether each geom of the model is an arm or gripper geom, (ngeom,) bool (read only)."""
        return self._robot

    @property
    def category(self) -> np.ndarray:
        """Each geom's category as the robot's contact partner, (ngeom,) int64 indices into
        :data:`CONTACT_CATEGORIES` (read only)."""
        return self._category

    def peak_forces(self, data: mujoco.MjData) -> np.ndarray:
        """The largest normal force (N) of the robot's current contacts per category.

        Returns:
            (4,) in :data:`CONTACT_CATEGORIES` order; 0 where the robot touches nothing of it.
        """
        peaks = np.zeros(len(CONTACT_CATEGORIES))
        ncon = data.ncon
        if not ncon:
            return peaks
        geoms = data.contact.geom[:ncon]
        first, second = self._robot[geoms[:, 0]], self._robot[geoms[:, 1]]
        address = data.contact.efc_address[:ncon]
        robot = (first | second) & (address >= 0)
        if not robot.any():
            return peaks
        other = np.where(first, geoms[:, 1], geoms[:, 0])[robot]
        normal = np.abs(data.efc_force[address[robot]])
        np.maximum.at(peaks, self._category[other], normal)
        return peaks
