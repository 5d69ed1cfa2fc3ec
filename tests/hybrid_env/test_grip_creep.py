"""How far a block held far inside its friction cone creeps in the hand, in the TCP frame,
through the hybrid's fastest reach (issue 16: a real pad holds it within 1 mm). The pads'
contact model is in ``hybrid_env/assets/gripper.xml``; that sliding starts at the friction
limit is ``test_grip_hold``.

The measurement: one hybrid episode (exact perception, the seed's patch of blocks) runs the
hybrid tree's grasp options one at a time -- ``gripper(open)``, ``reach(grasp)``,
``fine(grasp)``, ``gripper(close)``, ``move(up)`` -- then ``reach(assembly)``, the fastest move
of a held block. From the end of the grasp (after ``move(up)``) to the end of
``reach(assembly)`` the block's position in the TCP frame is sampled at every 1 ms physics step;
the creep is its largest distance (m) from where it was at the end of the grasp. The inertial
load of the reach is well under 1 % of the pads' friction capacity.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import hybrid_env  # noqa: F401  (registers the envs)
from hybrid_env.grasping import block_pose_in_tcp
from hybrid_env.options import OptionLibrary, SimulatedRobot, default_library_path
from skills.options import OptionStatus
from skills.planning import seed_ompl

MAX_CREEP = 1e-3
"""Largest motion (m) of the held block in the TCP frame through the reach that issue 16 asks
for (a real rubber pad holds a block far inside its friction cone within a millimetre). With the
pads' own contact (priority, 2 ms, impedance up to 0.99) it is 0.18-0.92 mm (iiwa 14) and
0.18-0.88 mm (iiwa 7) on patch seeds 0-3; with their contact mixed with the block's (a 12.5 ms
time constant) it was 1.4-6.2 mm."""
GRASP = ("gripper(open)", "reach(grasp)", "fine(grasp)", "gripper(close)", "move(up)")
"""The hybrid tree's grasp options, in its order (``configs/trees/hybrid.yaml``)."""
REACH = "reach(assembly)"
"""The reach that carries the held block from the feeder to the assembly site."""


@dataclass
class Creep:
    """A held block's motion in the hand through ``reach(assembly)``.

    Attributes:
        creep: largest distance (m) of the block from its grasp-end position, TCP frame.
        final: its distance (m) at the end of the reach.
        duration: simulated time (s) of the reach.
        tcp_speed: peak TCP speed (m/s, world) during the reach.
    """

    creep: float
    final: float
    duration: float
    tcp_speed: float


def _run(robot: SimulatedRobot, name: str) -> None:
    """Run option ``name`` to its end; raise if it does not succeed."""
    option = robot.option(name)
    result = option.can_start()
    if result.status is not OptionStatus.FAILURE:
        result = option.start()
        while not result.done:
            result = option.step()
    if result.status is not OptionStatus.SUCCESS:
        raise RuntimeError(f"{name} ended {result.status.value}: {result.reason}")


def _episode(robot: str, seed: int) -> tuple[gym.Env, SimulatedRobot]:
    """A reset exact-perception env of ``robot`` and its option provider: ``seed`` is both the
    episode's and the patch's (at the default layout the episode seed alone changes nothing)."""
    env = gym.make(
        "hybrid_env/IiwaBlockAssembly-v0", robot=robot, perception="exact", block_seed=seed
    ).unwrapped
    env.reset(seed=seed)
    return env, SimulatedRobot(env, OptionLibrary.load(default_library_path(robot)))


def reach_creep(robot: str, seed: int) -> Creep:
    """Grasp the episode's block, then measure its creep in the hand through ``reach(assembly)``.

    Raises:
        RuntimeError: an option of the grasp or the reach fails.
    """
    seed_ompl(seed + 1)
    env, sim = _episode(robot, seed)
    scene, data = env.scene, env.data
    try:
        for name in GRASP:
            _run(sim, name)
        start = block_pose_in_tcp(scene, data, 0)[0]
        t0 = data.time
        distances: list[float] = []
        speeds: list[float] = []
        step = sim.physics_step
        velocity = np.zeros(6)

        def recorded() -> None:
            step()
            distances.append(float(np.linalg.norm(block_pose_in_tcp(scene, data, 0)[0] - start)))
            mujoco.mj_objectVelocity(
                scene.model, data, mujoco.mjtObj.mjOBJ_SITE, scene.tcp_site, velocity, 0
            )
            speeds.append(float(np.linalg.norm(velocity[3:])))

        sim.physics_step = recorded
        _run(sim, REACH)
        return Creep(max(distances), distances[-1], data.time - t0, max(speeds))
    finally:
        sim.close()
        env.close()


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["iiwa14", "iiwa7"])
def test_a_held_block_stays_within_a_millimetre_through_the_reach(robot: str) -> None:
    creep = reach_creep(robot, 2)
    assert creep.tcp_speed > 0.4, f"the reach peaked at {creep.tcp_speed:.2f} m/s only"
    assert creep.creep < MAX_CREEP, f"the block crept {creep.creep * 1e3:.2f} mm in the hand"
