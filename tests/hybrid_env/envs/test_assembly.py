"""The low-level Gymnasium env: conventions, determinism, robustness, rendering, solvability."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import hybrid_env  # noqa: F401  (registers the env ids)
from hybrid_env.envs.arguments import EnvSpecError
from hybrid_env.envs.oracle import ScriptedOracle

ENV_ID = "hybrid_env/IiwaBlockAssembly-v0"


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["iiwa14", "iiwa7"])
@pytest.mark.parametrize("perception", ["exact", "position_only"])
def test_gymnasium_and_sb3_env_checkers_pass(robot, perception):
    noise = 0.002 if perception == "position_only" else 0.0
    env = gym.make(ENV_ID, robot=robot, perception=perception, perception_noise=noise)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=False)
    env.close()


def _rollout(seed: int, steps: int) -> list[np.ndarray]:
    env = gym.make(ENV_ID, pick_offset=0.1, place_offset=0.1)
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(123)
    observations = [obs["observation"].copy()]
    for _ in range(steps):
        obs, *_ = env.step(env.action_space.sample())
        observations.append(obs["observation"].copy())
    env.close()
    return observations


@pytest.mark.slow
def test_same_seed_same_episode_and_different_seeds_differ():
    first, second = _rollout(5, 100), _rollout(5, 100)
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)
    other = _rollout(6, 1)
    assert not np.allclose(first[0], other[0])


def test_reward_functions_agree_with_step():
    env = gym.make(ENV_ID, reward_type="dense").unwrapped
    obs, _ = env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(5):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert reward == pytest.approx(
            float(env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        )
        assert reward == pytest.approx(
            info["reward_position"] + info["reward_orientation"] + info["reward_success"]
        )
        assert (
            bool(env.compute_terminated(obs["achieved_goal"], obs["desired_goal"], info))
            == terminated
        )
        assert (
            bool(env.compute_truncated(obs["achieved_goal"], obs["desired_goal"], info))
            == truncated
        )
    batch = np.stack([obs["achieved_goal"]] * 4)
    rewards = env.compute_reward(batch, np.stack([obs["desired_goal"]] * 4), [info] * 4)
    assert rewards.shape == (4,)
    assert np.allclose(rewards, reward)


def test_goal_conditioned_observation_in_both_perception_modes():
    exact = gym.make(ENV_ID).unwrapped
    obs, _ = exact.reset(seed=1)
    np.testing.assert_allclose(obs["observation"][35:42], obs["achieved_goal"], atol=1e-12)
    np.testing.assert_allclose(obs["observation"][42:49], obs["desired_goal"], atol=1e-12)
    blind = gym.make(ENV_ID, perception="position_only", perception_bias=(0.01, 0.0, 0.0)).unwrapped
    obs, _ = blind.reset(seed=1)
    np.testing.assert_allclose(obs["observation"][38:42], [1, 0, 0, 0])
    np.testing.assert_allclose(obs["observation"][45:49], [1, 0, 0, 0])
    np.testing.assert_allclose(obs["observation"][35:38] - obs["achieved_goal"][:3], [0.01, 0, 0])


def test_invalid_arguments_name_the_accepted_values():
    with pytest.raises(ValueError, match="iiwa7, iiwa14"):
        gym.make(ENV_ID, robot="ur10")
    with pytest.raises(ValueError, match="exact, position_only"):
        gym.make(ENV_ID, perception="lidar")
    with pytest.raises(EnvSpecError, match="sparse, dense"):
        gym.make(ENV_ID, reward_type="shaped")
    with pytest.raises(EnvSpecError, match="whole number"):
        gym.make(ENV_ID, control_freq=30)
    with pytest.raises(EnvSpecError, match="fixed, variable"):
        gym.make(ENV_ID, impedance_mode="adaptive")
    with pytest.raises(EnvSpecError, match="rgb_array"):
        gym.make(ENV_ID, render_mode="video")
    with pytest.raises(EnvSpecError, match="range >= 0"):
        gym.make(ENV_ID, pick_offset=-0.1)
    with pytest.raises(ValueError, match="from 1 to 4"):
        gym.make(ENV_ID, n_blocks=7)


def test_nan_actions_are_refused_before_the_simulator():
    env = gym.make(ENV_ID).unwrapped
    env.reset(seed=0)
    before = env.data.qpos.copy()
    time_before = env.data.time
    for bad in (np.nan, np.inf, -np.inf):
        action = np.zeros(7, dtype=np.float32)
        action[2] = bad
        with pytest.raises(ValueError, match="NaN or infinite"):
            env.step(action)
    assert env.data.time == time_before
    np.testing.assert_array_equal(env.data.qpos, before)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(5))


def test_out_of_range_actions_are_clipped():
    env = gym.make(ENV_ID).unwrapped
    env.reset(seed=0)
    start, _ = env.reference_pose
    env.step(np.array([50.0, 0, 0, 0, 0, 0, -3.0]))
    moved, _ = env.reference_pose
    assert moved[0] - start[0] == pytest.approx(0.02, abs=1e-12)


def test_instability_truncates_and_reset_recovers():
    env = gym.make(ENV_ID).unwrapped
    obs, _ = env.reset(seed=0)
    env.data.qvel[:] = 1e12
    obs2, _, terminated, truncated, info = env.step(np.zeros(7, dtype=np.float32))
    assert truncated and not terminated and info["sim_unstable"]
    assert all(np.all(np.isfinite(v)) for v in obs2.values())
    obs3, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs3["observation"], obs["observation"])
    *_, info4 = env.step(np.zeros(7, dtype=np.float32))
    assert not info4["sim_unstable"]


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(
        st.lists(
            st.one_of(st.floats(-5, 5), st.sampled_from([-1.0, 1.0, -1e6, 1e6, 0.0])),
            min_size=7,
            max_size=7,
        ),
        min_size=1,
        max_size=25,
    )
)
def test_random_action_sequences_never_give_nan_observations(actions):
    env = _shared_env()
    obs, _ = env.reset(seed=3)
    for action in actions:
        obs, reward, terminated, truncated, _ = env.step(np.array(action, dtype=np.float32))
        assert all(np.all(np.isfinite(v)) for v in obs.values())
        assert np.isfinite(reward)
        if terminated or truncated:
            break


_ENV_CACHE: dict[str, gym.Env] = {}


def _shared_env() -> gym.Env:
    if "env" not in _ENV_CACHE:
        _ENV_CACHE["env"] = gym.make(ENV_ID).unwrapped
    return _ENV_CACHE["env"]


def test_rgb_and_depth_frames_show_the_scene():
    env = gym.make(ENV_ID, render_mode="rgb_array", width=160, height=120).unwrapped
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 20 and len(np.unique(frame.reshape(-1, 3), axis=0)) > 200
    env.close()
    depth_env = gym.make(ENV_ID, render_mode="depth_array", width=160, height=120).unwrapped
    depth_env.reset(seed=0)
    depth = depth_env.render()
    assert depth.shape == (120, 160) and np.all(np.isfinite(depth))
    # the table is about 1.5 to 2.5 m from the front camera
    assert 0.5 < float(np.median(depth)) < 4.0 and depth.std() > 0.05
    depth_env.close()


def test_human_render_mode_without_a_display_says_so(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = gym.make(ENV_ID, render_mode="human").unwrapped
    with pytest.raises(EnvSpecError, match="needs a display"):
        env.reset(seed=0)


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["async", "subproc"])
def test_vectorised_envs_run_1000_steps(mode):
    """1000 vector steps of 2 worker processes each (at 100 Hz control to keep the test short).

    Worker processes import the package through gymnasium's ``module:id`` form."""
    env_id = "hybrid_env:" + ENV_ID
    if mode == "async":
        envs = gym.make_vec(env_id, num_envs=2, vectorization_mode="async", control_freq=100)
        envs.reset(seed=0)
        envs.action_space.seed(0)
        for _ in range(1000):
            obs, *_ = envs.step(envs.action_space.sample())
    else:
        from stable_baselines3.common.env_util import make_vec_env
        from stable_baselines3.common.vec_env import SubprocVecEnv

        envs = make_vec_env(
            env_id, n_envs=2, seed=0, vec_env_cls=SubprocVecEnv, env_kwargs={"control_freq": 100}
        )
        envs.reset()
        envs.action_space.seed(0)
        for _ in range(1000):
            obs, *_ = envs.step(np.stack([envs.action_space.sample() for _ in range(2)]))
    assert obs["observation"].shape == (2, 49) and np.all(np.isfinite(obs["observation"]))
    envs.close()


@pytest.mark.slow
def test_scripted_oracle_solves_at_least_90_percent_of_20_seeded_episodes():
    successes = []
    for seed in range(20):
        # the oracle is not safe: it turns joint 7 at up to 98 % of its speed limit and onto its
        # position limit and presses with 19 N·m on joint 2, so the safety controller stops it
        env = gym.make(ENV_ID, block_seed=seed, pick_offset=0.05, place_offset=0.05, safety="off")
        env.reset(seed=seed)
        oracle = ScriptedOracle(env.unwrapped)
        info = {}
        for _ in range(800):
            _, _, terminated, truncated, info = env.step(oracle.act())
            if terminated or truncated:
                break
        successes.append(bool(info["is_success"]))
        env.close()
    assert sum(successes) >= 18, successes
