"""The safety controller in the env: it observes without changing the physics, prevents joint
speeds above their limits under extreme actions, detects a collision with a fixed box within
20 ms of the first contact, stops with a reason that ends the episode and fails the options."""

from __future__ import annotations

from collections.abc import Iterator

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
from hybrid_env.options import OptionLibrary, SimulatedRobot
from hybrid_env.options.library import default_library_path
from skills.options import OptionStatus

DETECTION_TIME = 0.020
"""Largest time (s) from the first robot–box contact to the stop."""
EXTREME_STEPS = 300
"""Env steps of extreme (random ±1) actions."""
HOLD_TIME = 0.5
"""Physics time (s) the stopped robot is watched after the stop."""


@pytest.fixture(scope="module", params=["iiwa14", "iiwa7"])
def env(request: pytest.FixtureRequest) -> Iterator[IiwaBlockAssemblyEnv]:
    environment = IiwaBlockAssemblyEnv(robot=request.param)
    yield environment
    environment.close()


def _watch_speed(env: IiwaBlockAssemblyEnv, peak: np.ndarray) -> None:
    """Track the largest |qd| / limit of every joint after each physics step."""
    limit = env.scene.robot.limits.velocity
    observe = env.after_substep

    def after_substep() -> None:
        observe()
        np.maximum(peak, np.abs(env.data.qvel[env.scene.arm_dof]) / limit, out=peak)

    env.after_substep = after_substep  # type: ignore[method-assign]


def test_extreme_actions_never_exceed_a_speed_limit(env: IiwaBlockAssemblyEnv) -> None:
    env.reset(seed=3)
    peak = np.zeros(7)
    _watch_speed(env, peak)
    rng = np.random.default_rng(3)
    terminated = False
    for _ in range(EXTREME_STEPS):
        obs, _, terminated, truncated, info = env.step(rng.choice([-1.0, 1.0], 7))
        if terminated or truncated:
            break
    assert terminated and info["safety_stop"] is not None
    assert env.compute_terminated(obs["achieved_goal"], obs["desired_goal"], info)
    batch = env.compute_terminated(
        np.stack([obs["achieved_goal"]] * 2), np.stack([obs["desired_goal"]] * 2), [info, {}]
    )
    np.testing.assert_array_equal(batch, [True, False])
    stop = env.safety.stop
    assert stop is not None
    assert stop.monitor in ("axis_velocity", "axis_range", "cartesian_velocity")
    assert stop.reason == info["safety_stop"]
    for _ in range(round(HOLD_TIME / env.model.opt.timestep)):
        env.physics_step()
    del env.after_substep
    assert float(peak.max()) < 1.0
    assert float(np.max(np.abs(env.data.qvel[env.scene.arm_dof]))) < 1e-2  # stopped and held
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(7))
    env.reset(seed=0)
    assert env.safety.stop is None


def test_safety_only_observes_until_it_stops() -> None:
    watched, unwatched = IiwaBlockAssemblyEnv(), IiwaBlockAssemblyEnv(safety="off")
    rng = np.random.default_rng(0)
    watched.reset(seed=5)
    unwatched.reset(seed=5)
    for _ in range(10):
        action = rng.uniform(-0.5, 0.5, 7)
        watched.step(action)
        unwatched.step(action)
    assert watched.safety.stop is None and unwatched.safety.estimate is None
    np.testing.assert_array_equal(watched.data.qpos, unwatched.data.qpos)
    np.testing.assert_array_equal(watched.data.qvel, unwatched.data.qvel)


def _box_in_path(env: IiwaBlockAssemblyEnv, distance: float) -> int:
    """Turn the (contact-free) feeder plate into a fixed 10 x 10 x 30 cm box ``distance`` m
    along +y from the TCP; returns its geom id. The test edits the compiled model, so MuJoCo's
    midphase (whose bounding volumes were built at compile time) is switched off."""
    model = env.model
    box = model.geom("feeder").id
    half = np.array([0.05, 0.05, 0.15])
    tcp = env.data.site_xpos[env.scene.tcp_site]
    model.geom_size[box] = half
    model.geom_pos[box] = tcp + np.array([0.0, distance + half[1], 0.0])
    model.geom_rbound[box] = np.linalg.norm(half)
    model.geom_aabb[box] = np.concatenate([np.zeros(3), half])
    model.geom_contype[box] = model.geom_conaffinity[box] = 1
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_MIDPHASE)
    return box


def test_collision_with_a_box_stops_within_20_ms() -> None:
    env = IiwaBlockAssemblyEnv()
    env.reset(seed=0)
    box = _box_in_path(env, 0.2)
    robot = set(env.scene.robot_geoms.tolist())
    first_contact: list[float] = []
    observe = env.after_substep

    def after_substep() -> None:
        observe()
        data = env.data
        for contact in data.contact[: data.ncon]:
            geoms = set(contact.geom.tolist())
            if not first_contact and box in geoms and geoms & robot:
                first_contact.append(float(data.time))

    env.after_substep = after_substep  # type: ignore[method-assign]
    action = np.zeros(7)
    action[1] = 0.5  # the reference moves 1 cm per 50 ms step along +y: 0.2 m/s
    for _ in range(40):
        _, _, terminated, _, info = env.step(action)
        if terminated:
            break
    stop = env.safety.stop
    assert first_contact and stop is not None, "the arm did not reach the box or did not stop"
    assert stop.monitor == "collision" and info["safety_stop"] == stop.reason
    assert 0.0 <= stop.time - first_contact[0] <= DETECTION_TIME


def test_options_fail_with_the_stop_reason() -> None:
    env = IiwaBlockAssemblyEnv()
    env.reset(seed=0)
    robot = SimulatedRobot(env, OptionLibrary.load(default_library_path("iiwa14")))
    try:
        option = robot.option("gripper(open)")
        assert option.can_start().status is OptionStatus.SUCCESS
        assert option.start().status is OptionStatus.RUNNING
        elbow = env.model.body("robot/link4").id
        env.data.xfrc_applied[elbow, :3] = [0.0, 300.0, 0.0]  # a hard shove on the elbow
        result = option.step()
        env.data.xfrc_applied[elbow] = 0.0
        assert result.status is OptionStatus.FAILURE
        assert "collision detection" in result.reason
        assert env.safety.reason is not None and env.safety.reason in result.reason
        later = robot.option("gripper(close)").can_start()
        assert later.status is OptionStatus.FAILURE and env.safety.reason in later.reason
    finally:
        robot.close()
