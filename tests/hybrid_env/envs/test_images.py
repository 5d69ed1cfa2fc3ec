"""The ``rgbd`` observation mode: spaces, what the image shows, env checkers, PPO, copies."""

import copy
import re

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3 import PPO
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.preprocessing import is_image_space

import hybrid_env  # noqa: F401  (registers the env ids)
from hybrid_env.envs.arguments import EnvSpecError
from hybrid_env.envs.images import (
    DEPTH_RANGE,
    IMAGE_KEY,
    decode_depth,
    encode_depth,
    render_size,
    resize_depth,
)
from hybrid_env.perception.camera.model import CameraModel

ENV_ID = "hybrid_env/IiwaBlockAssembly-v0"
OPTIONS_ID = "hybrid_env/IiwaBlockAssemblyOptions-v0"
STATE_KEYS = ("observation", "achieved_goal", "desired_goal")
MOVE_STEPS = 40
"""Env steps of actions toward the base, the feeder's side and down (the guard lets the TCP lead
about 1 cm a step) that bring the TCP from (0.6, 0) m to (0.37, -0.35) m and 12 cm lower, into
the camera's view, short of the elbow's safety range."""
NEIGHBOURHOOD = 2
"""Half-width (pixels) of the patch around the TCP's pixel."""


@pytest.fixture(scope="module")
def env():
    env = gym.make(ENV_ID, observation_mode="rgbd")
    yield env
    env.close()


def test_the_rgbd_space_is_an_sb3_image_space_and_holds_the_observation(env):
    space = env.observation_space[IMAGE_KEY]
    assert space.shape == (84, 84, 4) and space.dtype == np.uint8
    assert np.all(space.low == 0) and np.all(space.high == 255) and is_image_space(space)
    obs, _ = env.reset(seed=0)
    assert obs.keys() == env.observation_space.spaces.keys()
    assert obs[IMAGE_KEY].shape == (84, 84, 4) and obs[IMAGE_KEY].dtype == np.uint8
    assert env.observation_space.contains(obs)
    depth = decode_depth(obs[IMAGE_KEY][..., 3])
    # the table fills the view about 1 m below the camera; the left invalid band is 0
    assert 0.98 < np.median(depth[depth > 0]) < 1.02
    assert np.all(depth[:, 0] == 0.0) and 0.0 < np.mean(depth == 0.0) < 0.1


def test_render_size_keeps_the_depth_streams_aspect_and_covers_the_image():
    assert render_size((84, 84)) == (90, 159)
    assert render_size((90, 159)) == (90, 159)
    assert render_size((120, 84)) == (120, 212)


def test_the_depth_code_round_trips_within_half_a_step():
    depth = np.linspace(*DEPTH_RANGE, 1000, dtype=np.float32)
    step = (DEPTH_RANGE[1] - DEPTH_RANGE[0]) / 254
    assert np.max(np.abs(decode_depth(encode_depth(depth)) - depth)) <= step / 2 + 1e-6
    assert encode_depth(np.zeros(3, np.float32)).tolist() == [0, 0, 0]
    assert encode_depth(np.array([0.1, 5.0], np.float32)).tolist() == [1, 255]


def test_resizing_averages_valid_depth_only():
    depth = np.full((4, 4), 0.8, np.float32)
    depth[:, :2] = 0.0
    depth[0, 2] = 0.0
    resized = resize_depth(depth, (2, 2))
    np.testing.assert_allclose(resized, [[0.0, 0.8], [0.0, 0.8]], atol=1e-6)


def _depth_near(obs, pixel):
    col, row = np.rint(pixel).astype(int)
    depth = decode_depth(obs[IMAGE_KEY][..., 3])
    return depth[
        row - NEIGHBOURHOOD : row + NEIGHBOURHOOD + 1, col - NEIGHBOURHOOD : col + NEIGHBOURHOOD + 1
    ]


def test_the_depth_image_shows_the_arm_moving_over_the_table(env):
    before, _ = env.reset(seed=1)
    action = np.zeros(7)
    action[:3] = -0.6, -1.0, -0.5
    for _ in range(MOVE_STEPS):
        after, *_ = env.step(action)
    unwrapped = env.unwrapped
    tcp = unwrapped.data.site_xpos[unwrapped.scene.tcp_site]
    height, width = render_size((84, 84))
    pixel = CameraModel(width=width, height=height).project(tcp)
    pixel = (pixel + 0.5) * np.array([84 / width, 84 / height]) - 0.5
    inside = pixel.min() >= NEIGHBOURHOOD + 1 and pixel.max() <= 84 - NEIGHBOURHOOD - 2
    assert inside, f"the TCP's patch is not in view: pixel {pixel}"
    change = np.mean(np.abs(_depth_near(after, pixel) - _depth_near(before, pixel)))
    assert change > 0.01  # m: the gripper now where the table was
    # far from the arm (the top-right corner) only the sensor noise changes
    corner = np.mean(np.abs(_depth_near(after, (78, 5)) - _depth_near(before, (78, 5))))
    assert corner < 0.005
    colour = np.abs(after[IMAGE_KEY][..., :3].astype(int) - before[IMAGE_KEY][..., :3])
    assert colour.mean() > 1.0


def test_gymnasium_and_sb3_env_checkers_pass_with_rgbd(env):
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=False)


def test_ppo_with_multi_input_policy_learns_on_the_rgbd_env(env):
    model = PPO("MultiInputPolicy", env, n_steps=8, batch_size=8, n_epochs=1, seed=0, device="cpu")
    assert "rgbd" in model.policy.features_extractor.extractors
    assert type(model.policy.features_extractor.extractors["rgbd"]).__name__ == "NatureCNN"
    model.learn(total_timesteps=8)
    assert model.num_timesteps == 8


def test_rgbd_leaves_the_state_observation_as_it_is(env):
    state = gym.make(ENV_ID)
    assert tuple(sorted(state.observation_space.spaces)) == tuple(sorted(STATE_KEYS))
    obs_state, _ = state.reset(seed=4)
    obs_rgbd, _ = env.reset(seed=4)
    actions = np.random.default_rng(4).uniform(-1, 1, (5, 7))
    for action in actions:
        for key in STATE_KEYS:
            np.testing.assert_array_equal(obs_state[key], obs_rgbd[key])
        obs_state, *_ = state.step(action)
        obs_rgbd, *_ = env.step(action)
    state.close()


def test_a_copy_observes_the_same_images(env):
    env.reset(seed=5)
    env.step(np.zeros(7))
    clone = copy.deepcopy(env)
    actions = np.random.default_rng(5).uniform(-1, 1, (2, 7))
    for action in actions:
        original, copied = env.step(action)[0], clone.step(action)[0]
        for key, value in original.items():
            np.testing.assert_array_equal(copied[key], value)
    clone.close()


def test_repeated_observations_of_one_instant_are_identical(env):
    env.reset(seed=6)
    first = env.unwrapped.observation()[IMAGE_KEY]
    np.testing.assert_array_equal(env.unwrapped.observation()[IMAGE_KEY], first)
    second = env.step(np.zeros(7))[0][IMAGE_KEY]
    assert not np.array_equal(first[..., 3], second[..., 3])  # a new noise draw each step


def test_the_options_env_passes_the_image_on():
    env = gym.make(OPTIONS_ID, observation_mode="rgbd", image_size=(48, 64))
    assert env.observation_space[IMAGE_KEY].shape == (48, 64, 4)
    env.close()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"observation_mode": "rgb"}, "accepted: state, rgbd"),
        ({"observation_mode": "rgbd", "image_size": (20, 84)}, "height in [36, 480]"),
        ({"observation_mode": "rgbd", "image_size": 84}, "(height, width) integers"),
        ({"image_size": (84.0, 84)}, "image_size"),
    ],
)
def test_invalid_observation_arguments_name_the_accepted_values(kwargs, message):
    with pytest.raises(EnvSpecError, match=re.escape(message)):
        gym.make(ENV_ID, **kwargs)
