"""Contacts felt through the momentum observer: where a point contact acts, and the compliant
fine skills and the retreat in the simulated work cell, with injected perception errors."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from hybrid_env.grasping import grasp_tcp_in_block
from hybrid_env.options import OptionLibrary, SimulatedRobot, default_library_path
from hybrid_env.options.contact import ContactSense, contact_offset
from hybrid_env.perception import PerceivedPose
from hybrid_env.strategies import TREE_DIR, strategy_library
from skills import spatial
from skills.options import OptionStatus
from skills.planning import seed_ompl
from skills.tree import load_tree, run_tree


def test_a_point_contact_is_located_from_its_force_and_moment() -> None:
    r = np.array([0.03, -0.04, -0.015])
    force = np.array([0.0, 0.0, 5.0])
    offset = contact_offset(force, np.cross(r, force))
    assert np.allclose(offset, r[:2], atol=1e-12)
    assert np.allclose(contact_offset(np.zeros(3), np.ones(3)), 0.0)


def _episode(
    seed: int,
    shift_block: np.ndarray | None = None,
    shift_slot: np.ndarray | None = None,
    strategy: str = "hybrid",
) -> tuple[gym.Env, SimulatedRobot]:
    """A position-only episode of the iiwa 14 with the option library as ``strategy`` runs it;
    ``shift_block`` and ``shift_slot`` (m, world) are added to every perceived position of the
    block and of the slot (injected perception errors); without them that perception is exact."""
    seed_ompl(seed + 1)
    env = gym.make(
        "hybrid_env/IiwaBlockAssembly-v0", robot="iiwa14", perception="position_only"
    ).unwrapped
    env.reset(seed=seed)
    shifts = {"block": shift_block, "slot": shift_slot}
    if shift_block is not None or shift_slot is not None:
        perceive = env.perceive

        def shifted(target: str) -> PerceivedPose:
            seen = perceive(target)
            shift = shifts[target]
            if shift is None:
                return seen
            return PerceivedPose(seen.position + shift, seen.quat, seen.has_orientation)

        env.perceive = shifted
    library = strategy_library(strategy, OptionLibrary.load(default_library_path("iiwa14")))
    return env, SimulatedRobot(env, library)


def _pad_side(env: gym.Env) -> np.ndarray:
    """The world direction (unit, horizontal) from the grasping TCP toward the static pads."""
    _, grasp_quat = grasp_tcp_in_block(env.scene, 0)
    block_quat = env.data.xquat[env.scene.block_bodies[0]]
    side = spatial.rotate(spatial.multiply(block_quat, grasp_quat), np.array([0.0, -1.0, 0.0]))
    side[2] = 0.0
    return side / np.linalg.norm(side)


@pytest.mark.slow
def test_a_grasp_whose_pads_land_on_the_block_recentres_and_the_tree_assembles() -> None:
    probe, _ = _episode(3)
    side = _pad_side(probe)
    probe.close()
    # perceived 14 mm away from the pads: the pads come down 6 mm over the block's edge
    env, robot = _episode(3, shift_block=-0.014 * side)
    try:
        run = run_tree(load_tree(TREE_DIR / "hybrid.yaml", robot), max_ticks=20_000)
    finally:
        robot.close()
    grasps = [r for r in run.log if r.leaf == "fine(grasp)"]
    assert grasps and "re-centre" in grasps[0].reason, grasps
    body = env.scene.block_bodies[0]
    error = np.linalg.norm(env.data.xpos[body] - env.scene.target_pose(0)[0])
    assert run.success and error < 0.005, (run.reason, error)
    assert env.peak_forces["peak_force_block"] < 150.0
    env.close()


@pytest.mark.slow
def test_a_retreat_from_an_open_hand_at_the_block_rises_straight_up_without_moving_it() -> None:
    env, robot = _episode(3)
    try:
        for name in ("gripper(open)", "reach(grasp)", "fine(grasp)"):
            option = robot.option(name)
            assert option.can_start().status is not OptionStatus.FAILURE
            result = option.start()
            while not result.done:
                result = option.step()
            assert result.status is OptionStatus.SUCCESS, result.reason
        body = env.scene.block_bodies[0]
        block_before = env.data.xpos[body].copy()
        tcp_before = env.data.site_xpos[env.scene.tcp_site].copy()
        retreat = robot.option("retreat(up)")
        result = retreat.start()
        path = []
        while not result.done:
            opening = retreat._gripper is not None
            result = retreat.step()
            if not opening:  # the rise, once the hand is open
                path.append(env.data.site_xpos[env.scene.tcp_site].copy())
        assert result.status is OptionStatus.SUCCESS, result.reason
        path = np.array(path)
        # the reference rises straight up; the measured TCP strays sideways by the impedance
        # controller's tracking error of a 10 cm minimum-jerk rise (5.4 mm at most here), and
        # the fingertips are above the block's top long before that
        assert np.max(np.linalg.norm(path[:, :2] - path[0, :2], axis=1)) < 0.006
        assert path[-1, 2] - tcp_before[2] > 0.08
        assert env.data.ctrl[env.scene.gripper_actuator] > 0.5
        assert np.linalg.norm(env.data.xpos[body] - block_before) < 0.002
    finally:
        robot.close()
        env.close()


def test_a_vertical_perception_error_moves_no_fine_goal_and_a_horizontal_one_does() -> None:
    library = OptionLibrary.load(default_library_path("iiwa14"))
    goals = {}
    for name, shift in (("exact", None), ("down", (0, 0, -0.01)), ("up", (0, 0, 0.02))):
        vector = None if shift is None else np.array(shift, dtype=float)
        env, robot = _episode(4, shift_block=vector, shift_slot=vector)
        goals[name] = {skill: robot.fine_goal(library.fine[skill]) for skill in ("grasp", "place")}
        robot.close()
        env.close()
    for skill in ("grasp", "place"):
        assert np.allclose(goals["down"][skill], goals["exact"][skill], atol=1e-12)
        assert np.allclose(goals["up"][skill], goals["exact"][skill], atol=1e-12)
    env, robot = _episode(4, shift_block=np.array([0.004, -0.003, 0.0]))
    moved = robot.fine_goal(library.fine["grasp"]) - goals["exact"]["grasp"]
    robot.close()
    env.close()
    assert np.allclose(moved, [0.004, -0.003, 0.0], atol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("strategy", "reason", "assembled"),
    [("hybrid", "spiral search", True), ("hybrid_published", "did not reach the goal", False)],
)
def test_a_place_that_sees_its_slot_22_mm_off_feels_its_way_in_unless_it_runs_as_published(
    strategy: str, reason: str, assembled: bool
) -> None:
    # 22 mm along -x and +y: farther than a held block's 3 mm clearance in its slot by 7 times;
    # the published hybrid's plain DMP catches the block on a wall (measured: "did not reach the
    # goal within 11.71 s: 10.46 mm ... off", the block 25 mm from its slot)
    env, robot = _episode(3, shift_slot=np.array([-0.017, 0.014, 0.0]), strategy=strategy)
    try:
        run = run_tree(load_tree(TREE_DIR / f"{strategy}.yaml", robot), max_ticks=20_000)
    finally:
        robot.close()
    places = [r for r in run.log if r.leaf == "fine(place)"]
    assert places and reason in places[-1].reason, places
    body = env.scene.block_bodies[0]
    error = np.linalg.norm(env.data.xpos[body] - env.scene.target_pose(0)[0])
    assert run.success is assembled, run.reason
    assert error < 0.005 if assembled else error > 0.01, error
    assert env.peak_forces["peak_force_environment"] < 60.0
    assert env.peak_forces["peak_force_block"] < 60.0
    env.close()


def test_a_library_with_its_sensing_off_feels_nothing() -> None:
    class Observer:
        filtered_wrench = np.zeros(6)

    library = OptionLibrary.load(default_library_path("iiwa14"))
    observer = Observer()
    for settings, felt in (
        (library.contact, True),
        (strategy_library("hybrid_published", library).contact, False),
    ):
        sense = ContactSense(observer, settings, 0.001)
        observer.filtered_wrench = np.zeros(6)
        sense.reset()
        observer.filtered_wrench = np.array([0.0, 0.0, 10.0, 0.0, 0.0, 0.0])
        assert sense.available is felt
        assert any(sense.update(0.001) for _ in range(20)) is felt
    assert strategy_library("hybrid", library) is library
