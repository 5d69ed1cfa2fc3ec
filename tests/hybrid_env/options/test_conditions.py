"""The reach options' initiation conditions with the feeder and the site moved far from where
their configurations were stored."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import hybrid_env  # noqa: F401  (registers the env ids)
from hybrid_env.options import OptionLibrary, SimulatedRobot, default_library_path
from hybrid_env.options.conditions import SITE_RADIUS, reach_site
from skills.options import OptionStatus

X40 = ((0.4, 0.4), (0.0, 0.0))
"""Both sites 40 cm along +x (the strategy benchmark's ``x40``)."""


@pytest.mark.parametrize("robot", ["iiwa14", "iiwa7"])
def test_a_stored_configuration_keeps_its_site_when_the_site_moves_40_cm(robot: str) -> None:
    """The stored grasp and assembly configurations are 0.4 m from the moved sites, beyond
    the site radius, and still belong to them: reach(assembly) needs a held block (before, at
    +40 cm it was allowed with an empty hand and reach(grasp) with a full one)."""
    env = gym.make(
        "hybrid_env/IiwaBlockAssembly-v0",
        robot=robot,
        perception="exact",
        pick_offset=X40,
        place_offset=X40,
    ).unwrapped
    env.reset(seed=0)
    sim = SimulatedRobot(env, OptionLibrary.load(default_library_path(robot)))
    try:
        for name, site, xy in (
            ("grasp", "feeder", env.scene.feeder_xy),
            ("assembly", "assembly", env.scene.assembly_xy),
        ):
            goal = sim.library.store.get(name)
            position, _ = env.scene.robot.tcp_pose(goal)
            assert np.linalg.norm(position[:2] - xy) > SITE_RADIUS
            assert reach_site(sim, goal) == site
        assert reach_site(sim, sim.library.store.get("home")) is None
        refused = sim.option("reach(assembly)").can_start()
        assert refused.status is OptionStatus.FAILURE
        assert "no block is held to take to the assembly" in refused.reason
        assert sim.option("reach(grasp)").can_start().status is not OptionStatus.FAILURE
    finally:
        sim.close()
        env.close()
