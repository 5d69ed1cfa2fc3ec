"""The feeder's and the assembly site's yaw as episode variations: the scene turned without
recompiling, the env's yaw ranges, fine goals and reach configurations that follow the yaw a
strategy is told, and the hybrid assembling at turned sites with exact perception."""

from __future__ import annotations

import math

import gymnasium as gym
import mujoco
import numpy as np
import pinocchio as pin
import pytest

import hybrid_env  # noqa: F401  (registers the env ids)
from hybrid_env.envs.arguments import EnvSpecError, yaw_range
from hybrid_env.errors import SceneSpecError
from hybrid_env.grasping import grasp_tcp_in_block
from hybrid_env.options import OptionLibrary, SimulatedRobot, default_library_path
from hybrid_env.options.goals import demonstrated_offsets, yaw_of
from hybrid_env.scene import SceneConfig, build_scene, yaw_quat
from hybrid_env.strategies import run_episode
from skills import spatial as quat
from skills.spatial import pose_inverse, pose_multiply

TEN_DEGREES = math.radians(10.0)


def test_move_layout_turns_the_site_and_the_feeder_blocks_without_recompiling() -> None:
    scene = build_scene(n_blocks=2)
    data = mujoco.MjData(scene.model)
    before = [scene.target_pose(k) for k in range(2)]
    centre = scene.assembly_xy.copy()
    scene.move_layout(scene.feeder_xy, scene.assembly_xy, feeder_yaw=0.3, assembly_yaw=0.5)
    assert scene.feeder_yaw == 0.3 and scene.assembly_yaw == 0.5
    for k in range(2):
        position, orientation = scene.target_pose(k)
        old_position, _ = before[k]
        # the slot turns about the patch centre, at the same height, with the patch's yaw
        offset, old_offset = position[:2] - centre, old_position[:2] - centre
        assert np.linalg.norm(offset) == pytest.approx(np.linalg.norm(old_offset), abs=1e-12)
        turned = math.atan2(offset[1], offset[0]) - math.atan2(old_offset[1], old_offset[0])
        if np.linalg.norm(offset) > 1e-3:
            assert math.remainder(turned, 2 * math.pi) == pytest.approx(0.5, abs=1e-9)
        assert position[2] == pytest.approx(old_position[2])
        assert quat.angle_between(orientation, yaw_quat(0.5)) < 1e-12
        np.testing.assert_allclose(
            scene.model.site_pos[scene.model.site(f"target_{k}").id], position, atol=1e-12
        )
    site = scene.model.body("assembly_site").id
    np.testing.assert_allclose(scene.model.body_quat[site], yaw_quat(0.5), atol=1e-12)
    scene.reset(data)
    for k, adr in enumerate(scene.block_qpos):
        assert yaw_of(data.qpos[adr + 3 : adr + 7]) == pytest.approx(0.3, abs=1e-12), k
    # None keeps the yaw; a position-only move leaves it
    scene.move_layout(scene.feeder_xy + np.array([0.05, 0.0]), scene.assembly_xy)
    assert scene.feeder_yaw == 0.3 and scene.assembly_yaw == 0.5
    with pytest.raises(SceneSpecError, match="assembly yaw must be a finite angle in radians"):
        scene.move_layout(scene.feeder_xy, scene.assembly_xy, assembly_yaw=math.nan)
    with pytest.raises(SceneSpecError, match="feeder yaw must be a finite angle in radians"):
        scene.move_layout(scene.feeder_xy, scene.assembly_xy, feeder_yaw="east")  # type: ignore[arg-type]
    assert scene.assembly_yaw == 0.5


def test_yaw_ranges_are_validated_with_what_is_accepted() -> None:
    np.testing.assert_array_equal(yaw_range("place_yaw", 0.2), [-0.2, 0.2])
    np.testing.assert_array_equal(yaw_range("place_yaw", (0.1, 0.1)), [0.1, 0.1])
    for bad in (-0.1, math.inf, 4.0, (0.3, 0.1), (0.0, 3.5), (0.0, 0.1, 0.2), "wide"):
        with pytest.raises(EnvSpecError, match=r"place_yaw must be a range r in \[0, 3.1416\]"):
            yaw_range("place_yaw", bad)  # type: ignore[arg-type]
    with pytest.raises(EnvSpecError, match="pick_yaw must be a range"):
        gym.make("hybrid_env/IiwaBlockAssembly-v0", pick_yaw=-1.0)


def test_env_draws_the_yaws_each_episode_and_a_fixed_yaw_leaves_the_draws_as_before() -> None:
    plain = gym.make("hybrid_env/IiwaBlockAssembly-v0", pick_offset=0.1, place_offset=0.1)
    fixed = gym.make(
        "hybrid_env/IiwaBlockAssembly-v0",
        pick_offset=0.1,
        place_offset=0.1,
        place_yaw=(TEN_DEGREES, TEN_DEGREES),
    )
    varied = gym.make(
        "hybrid_env/IiwaBlockAssembly-v0", pick_yaw=0.5, place_yaw=(-0.2, 0.4)
    ).unwrapped
    config = SceneConfig()
    for seed in range(3):
        plain.reset(seed=seed)
        fixed.reset(seed=seed)
        a, b = plain.unwrapped, fixed.unwrapped
        np.testing.assert_array_equal(a.scene.feeder_xy, b.scene.feeder_xy)
        np.testing.assert_array_equal(a.scene.assembly_xy, b.scene.assembly_xy)
        np.testing.assert_array_equal(a.data.qpos[a.scene.arm_qpos], b.data.qpos[b.scene.arm_qpos])
        assert b.scene.assembly_yaw == pytest.approx(config.assembly_yaw + TEN_DEGREES)
        assert a.scene.assembly_yaw == config.assembly_yaw
        varied.reset(seed=seed)
        assert abs(varied.scene.feeder_yaw - config.feeder_yaw) <= 0.5
        assert -0.2 <= varied.scene.assembly_yaw - config.assembly_yaw <= 0.4
    yaws = set()
    for seed in range(5):
        varied.reset(seed=seed)
        yaws.add(round(varied.scene.assembly_yaw, 9))
    assert len(yaws) == 5
    for env in (plain, fixed, varied):
        env.close()


def test_the_demonstrated_offsets_do_not_depend_on_the_current_layout() -> None:
    """The reference slot is the demonstrations' one: building the offsets in a turned layout
    (the old behaviour) would cancel the turn."""
    library = OptionLibrary.load(default_library_path("iiwa14"))
    reference = library.reference.spec
    default = demonstrated_offsets(reference, library.fine)
    turned = demonstrated_offsets(
        reference, library.fine, SceneConfig(assembly_yaw=0.5, feeder_yaw=0.2)
    )
    place = library.fine["place"].name
    assert quat.angle_between(default[place][1], turned[place][1]) > 0.4


@pytest.fixture(scope="module", params=["exact", "position_only"])
def turned(request: pytest.FixtureRequest) -> SimulatedRobot:
    """The hybrid's robot in an env whose site is turned by 10° and feeder by -10°."""
    env = gym.make(
        "hybrid_env/IiwaBlockAssembly-v0",
        perception=request.param,
        place_yaw=(TEN_DEGREES, TEN_DEGREES),
        pick_yaw=(-TEN_DEGREES, -TEN_DEGREES),
    ).unwrapped
    env.reset(seed=0)
    sim = SimulatedRobot(env, OptionLibrary.load(default_library_path("iiwa14")))
    yield sim
    sim.close()
    env.close()


def _tcp_yaw(sim: SimulatedRobot, q: np.ndarray) -> float:
    model = sim.scene.robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return yaw_of(quat.from_matrix(data.oMf[sim.scene.robot.tcp_frame].rotation))


def test_fine_goals_and_reaches_follow_the_yaw_the_strategy_is_told(turned) -> None:
    """Exact perception: the place goal is the demonstrated one turned with the site, the grasp
    goal keeps the demonstrated pose relative to the turned block's grasp, and the reaches'
    hands are turned by the site's and the feeder's yaw. Position-only perception is not told
    the yaw: its goals and reaches stay as demonstrated."""
    told = turned.env.perception.mode == "exact"
    library = turned.library
    place, grasp = library.fine["place"], library.fine["grasp"]
    site_turn = TEN_DEGREES if told else 0.0
    feeder_turn = -TEN_DEGREES if told else 0.0
    # the place goal's orientation: the demonstrated one turned about the vertical
    expected = quat.multiply(quat.about_z(site_turn), place.dmp.goal_quaternion)
    assert quat.angle_between(turned.fine_orientation(place), expected) < 1e-6
    # the grasp goal relative to the grasp of the block as it lies (exact) or as demonstrated
    feeder = turned.scene.feeder_pose(0)
    block = feeder if told else (feeder[0], yaw_quat(SceneConfig().feeder_yaw))
    frame = pose_multiply(block, grasp_tcp_in_block(turned.scene, 0))
    relative = pose_multiply(
        pose_inverse(frame), (turned.fine_goal(grasp), turned.fine_orientation(grasp))
    )
    assert np.linalg.norm(relative[0]) < 0.01
    demonstrated = pose_multiply(
        pose_inverse(
            pose_multiply(
                (feeder[0], yaw_quat(SceneConfig().feeder_yaw)),
                grasp_tcp_in_block(turned.scene, 0),
            )
        ),
        (grasp.dmp.goal_position, grasp.dmp.goal_quaternion),
    )
    assert quat.angle_between(relative[1], demonstrated[1]) < 1e-6
    for name, turn in (("grasp", feeder_turn), ("assembly", site_turn)):
        option = turned.option(f"reach({name})")
        stored = library.store.get(name)
        yaw = _tcp_yaw(turned, option.goal) - _tcp_yaw(turned, stored)
        assert math.remainder(yaw - turn, 2 * math.pi) == pytest.approx(0.0, abs=1e-4), name


@pytest.mark.slow
def test_the_hybrid_assembles_from_a_turned_feeder_at_a_turned_site_with_exact_perception() -> None:
    """One episode with both turns (the feeder by 10°, the site by 30°); `benchmarks.site_yaw`
    measures 10 episodes at each of 3°, 10°, 30° and -10°."""
    site = math.radians(30.0)
    result = run_episode(
        "hybrid",
        robot="iiwa14",
        perception="exact",
        seed=0,
        pick_yaw=(TEN_DEGREES, TEN_DEGREES),
        place_yaw=(site, site),
    )
    assert result.success, result.run.reason
    assert result.position_error < 0.005
    assert result.orientation_error < math.radians(2.0)


@pytest.mark.slow
def test_planning_only_with_exact_perception_places_at_a_turned_site() -> None:
    result = run_episode(
        "planning_only",
        robot="iiwa14",
        perception="exact",
        seed=0,
        place_yaw=(TEN_DEGREES, TEN_DEGREES),
    )
    assert result.success, result.run.reason
    assert result.orientation_error < math.radians(2.0)
