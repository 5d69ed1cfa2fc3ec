"""The arm's collision primitives clear each other over the legal joint range and still cover the
links: a dense sweep of every joint pair (the others at home and at two other configurations)
finds robot–robot contact only where the real arm folds its wrist onto its base, the flange
disc clears link 5 by at least 5 mm over joint 6's full range, and the split flange disc still
covers the whole disc."""

from __future__ import annotations

import itertools

import mujoco
import numpy as np
import pytest

from hybrid_env.robot import ROBOT_NAMES, arm_spec
from hybrid_env.scene import HOME_Q

GRID = 25
"""Grid points per joint in the pair sweep (over each joint's legal range)."""
BASES = {
    "home": HOME_Q,
    "zero": np.zeros(7),
    "mixed": np.array([0.5, -0.3, 1.0, 1.2, -1.0, -0.8, 0.7]),
}
"""Configurations (rad) of the joints not being swept."""
FOLDED_WRIST_HEIGHT = 0.15
"""Height (m) above the base plate below which a wrist centre (link 6's origin) lies so low at
the base that the real arm folds into it too (the gripper reaches 0.25 m past the wrist; the
iiwa 14's fingers touch link0 with the wrist 0.11 m high), and a contact with link0 is
genuine."""
FLANGE_CLEARANCE = 0.005
"""Smallest distance (m) that the flange disc keeps from link 5 over joint 6's range."""


@pytest.fixture(scope="module", params=ROBOT_NAMES)
def arm(request: pytest.FixtureRequest) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = arm_spec(request.param).compile()
    return model, mujoco.MjData(model)


def contacts_at(model: mujoco.MjModel, data: mujoco.MjData, q: np.ndarray) -> list[str]:
    """The geom pairs in contact at joint positions ``q`` (rad): kinematics and collision only."""
    data.qpos[:7] = q
    mujoco.mj_kinematics(model, data)
    mujoco.mj_collision(model, data)
    if not data.ncon:
        return []
    return [
        f"{model.geom(int(c.geom[0])).name}/{model.geom(int(c.geom[1])).name}"
        for c in data.contact[: data.ncon]
    ]


def test_pair_sweep_finds_contact_only_where_the_wrist_folds_onto_the_base(
    arm: tuple[mujoco.MjModel, mujoco.MjData],
) -> None:
    model, data = arm
    lower, upper = model.jnt_range[:7, 0], model.jnt_range[:7, 1]
    wrist = model.body("link6").id
    checked, folded = 0, 0
    for base in BASES.values():
        for i, j in itertools.combinations(range(7), 2):
            for a, b in itertools.product(
                np.linspace(lower[i], upper[i], GRID), np.linspace(lower[j], upper[j], GRID)
            ):
                q = base.copy()
                q[i], q[j] = a, b
                pairs = contacts_at(model, data, q)
                checked += 1
                if not pairs:
                    continue
                folded += 1
                assert all("link0_col" in pair for pair in pairs), (q, pairs)
                assert data.xpos[wrist, 2] < FOLDED_WRIST_HEIGHT, (q, pairs)
    assert checked == len(BASES) * 21 * GRID**2
    # the sweep does reach the folded-onto-the-base configurations
    assert 0 < folded < checked // 100


def test_flange_clears_link5_over_the_whole_range_of_joint6(
    arm: tuple[mujoco.MjModel, mujoco.MjData],
) -> None:
    model, data = arm
    link5 = model.geom("link5_col").id
    # link 7 and the gripper: the bodies after link 6
    colliding = (model.geom_contype | model.geom_conaffinity) != 0
    wrist_geoms = np.flatnonzero((model.geom_bodyid > model.body("link6").id) & colliding)
    assert model.geom("link7_col").id in wrist_geoms and len(wrist_geoms) == 9
    lower, upper = model.jnt_range[5]
    nearest = np.inf
    for base in BASES.values():
        for q6 in np.linspace(lower, upper, 201):
            q = base.copy()
            q[5] = q6
            data.qpos[:7] = q
            mujoco.mj_kinematics(model, data)
            for geom in wrist_geoms:
                distance = mujoco.mj_geomDistance(model, data, link5, int(geom), 0.1, None)
                nearest = min(nearest, distance)
    assert FLANGE_CLEARANCE < nearest < 0.02


def test_link6_and_link7_primitives_cover_the_whole_flange_disc(
    arm: tuple[mujoco.MjModel, mujoco.MjData],
) -> None:
    """Every point of the flange disc (radius 45 mm, 0 to 45 mm above joint 7, link 7's frame)
    lies inside link 6's capsule or link 7's cylinder."""
    model, _ = arm
    capsule = model.geom("link6_col")
    disc = model.geom("link7_col")
    radius6, half6 = capsule.size[0], capsule.size[1]
    # link 6's capsule axis ends at link 7's origin (its segment runs 2·half6 along -z)
    assert model.body("link7").pos[2] == pytest.approx(capsule.pos[2] + half6)
    radius7, half7, centre7 = disc.size[0], disc.size[1], disc.pos[2]
    rng = np.random.default_rng(0)
    r = 0.045 * np.sqrt(rng.uniform(size=20000))
    z = rng.uniform(0.0, 0.045, size=20000)
    in_capsule = np.hypot(r, np.maximum(z, 0.0)) <= radius6
    in_cylinder = (r <= radius7) & (np.abs(z - centre7) <= half7 + 1e-12)
    assert np.all(in_capsule | in_cylinder)
    assert in_capsule.mean() > 0.3 and in_cylinder.mean() > 0.3
