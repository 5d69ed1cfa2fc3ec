"""A person in the work cell: a fixed obstacle standing for one human body region, and the
ISO/TS 15066 force limits of that region.

The obstacle is a rigid box or capsule fixed in the world (body ``person``, its geom
``person/<region>``); robot contacts with it count as robot–person contacts
(:mod:`hybrid_env.scene.contacts`). The safety benchmark puts one in a reach path and compares
the peak robot–person force with :data:`BODY_REGION_LIMITS` of the region it stands for.

Limits: ISO/TS 15066:2016, Annex A, Table A.2, "maximum permissible force" per body region
(quasi-static contact: the body region clamped; transient contact: a free impact, the
standard's force multiplier of 2 on the quasi-static value). The head regions (skull and
forehead, face) are left out: the standard admits no transient contact with them, and no
obstacle of this cell stands for a head.

Frames and units: world frame, z up, metres, radians; quaternions (w, x, y, z); forces in N.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from hybrid_env.errors import SceneSpecError


@dataclass(frozen=True)
class BodyRegionLimit:
    """ISO/TS 15066 force limits of one body region.

    Attributes:
        quasi_static: maximum permissible force (N) of quasi-static (clamping) contact.
        transient: maximum permissible force (N) of transient (impact) contact.
    """

    quasi_static: float
    transient: float


BODY_REGION_LIMITS: dict[str, BodyRegionLimit] = {
    "neck": BodyRegionLimit(150.0, 300.0),
    "back_and_shoulders": BodyRegionLimit(210.0, 420.0),
    "chest": BodyRegionLimit(140.0, 280.0),
    "abdomen": BodyRegionLimit(110.0, 220.0),
    "pelvis": BodyRegionLimit(180.0, 360.0),
    "upper_arm_and_elbow": BodyRegionLimit(150.0, 300.0),
    "lower_arm_and_wrist": BodyRegionLimit(160.0, 320.0),
    "hand_and_fingers": BodyRegionLimit(140.0, 280.0),
    "thigh_and_knee": BodyRegionLimit(220.0, 440.0),
    "lower_leg": BodyRegionLimit(130.0, 260.0),
}
"""ISO/TS 15066:2016 Table A.2 force limits (N) per body region (see the module docstring)."""
PERSON_BODY = "person"
"""Name of the obstacle's body; its geom is named ``person/<region>``."""
PERSON_PREFIX = PERSON_BODY + "/"
"""Prefix of the names of the obstacle's geoms."""
SHAPES: dict[str, int] = {"box": 3, "capsule": 2}
"""Accepted obstacle shapes and how many size values each takes: a box's half-sizes (x, y, z),
a capsule's radius and half-length (along its local z axis), in metres."""
PERSON_RGBA = (0.95, 0.75, 0.6, 0.8)
"""Colour (RGBA) of the obstacle."""


@dataclass(frozen=True)
class PersonObstacle:
    """A fixed obstacle standing for one body region of a person.

    Attributes:
        region: a key of :data:`BODY_REGION_LIMITS`, e.g. ``"hand_and_fingers"``.
        shape: ``"box"`` or ``"capsule"``.
        size: a box's half-sizes (x, y, z) or a capsule's (radius, half-length), m.
        position: the centre (m, world).
        quat: the orientation (w, x, y, z, world); normalised when the scene is built.

    Raises:
        SceneSpecError: an unknown region or shape, a size of the wrong length or not positive,
            a non-finite position or a zero or non-finite quaternion.
    """

    region: str
    shape: str = "box"
    size: tuple[float, ...] = (0.04, 0.04, 0.04)
    position: tuple[float, float, float] = (0.5, 0.0, 1.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if self.region not in BODY_REGION_LIMITS:
            raise SceneSpecError(
                f"unknown body region {self.region!r}; accepted: {', '.join(BODY_REGION_LIMITS)}"
            )
        if self.shape not in SHAPES:
            raise SceneSpecError(
                f"unknown obstacle shape {self.shape!r}; accepted: {', '.join(SHAPES)}"
            )
        n = SHAPES[self.shape]
        if len(self.size) != n or not all(math.isfinite(s) and s > 0 for s in self.size):
            raise SceneSpecError(f"a {self.shape} obstacle needs {n} positive sizes (m)")
        if len(self.position) != 3 or not all(math.isfinite(p) for p in self.position):
            raise SceneSpecError("the obstacle position must be 3 finite coordinates (m)")
        norm = math.hypot(*self.quat) if len(self.quat) == 4 else math.nan
        if not (math.isfinite(norm) and norm > 0):
            raise SceneSpecError("the obstacle quat must be 4 finite numbers (w, x, y, z), not 0")

    @property
    def limits(self) -> BodyRegionLimit:
        """The ISO/TS 15066 force limits of the region it stands for."""
        return BODY_REGION_LIMITS[self.region]


def add_person(spec: mujoco.MjSpec, obstacle: PersonObstacle) -> None:
    """Add the obstacle to ``spec``'s world as the fixed body :data:`PERSON_BODY`."""
    quat = np.asarray(obstacle.quat, dtype=float)
    body = spec.worldbody.add_body(
        name=PERSON_BODY, pos=list(obstacle.position), quat=quat / np.linalg.norm(quat)
    )
    kind = mujoco.mjtGeom.mjGEOM_BOX if obstacle.shape == "box" else mujoco.mjtGeom.mjGEOM_CAPSULE
    size = [*obstacle.size, 0.0][:3]
    body.add_geom(
        name=PERSON_PREFIX + obstacle.region, type=kind, size=size, rgba=list(PERSON_RGBA)
    )
