"""Steps outside an episode are refused (ResetNeeded); vector envs and the env checkers cope."""

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.vec_env import DummyVecEnv

import hybrid_env  # noqa: F401  (registers the env ids)

ENV_ID = "hybrid_env/IiwaBlockAssembly-v0"
OPTIONS_ID = "hybrid_env/IiwaBlockAssemblyOptions-v0"
QUICK_OPTIONS = ("gripper(open)", "gripper(close)")


def _put_block_in_its_slot(env: gym.Env) -> None:
    """Move the current block (at rest) into its slot: the next step ends the episode."""
    low = env.unwrapped.low if hasattr(env.unwrapped, "low") else env.unwrapped
    scene = low.scene
    adr = scene.block_qpos[0]
    position, quat = scene.target_pose(0)
    low.data.qpos[adr : adr + 3] = position
    low.data.qpos[adr + 3 : adr + 7] = quat
    mujoco.mj_forward(low.model, low.data)


def _make_unstable(env: gym.Env) -> None:
    low = env.unwrapped.low if hasattr(env.unwrapped, "low") else env.unwrapped
    low.data.qvel[:] = 1e12


@pytest.mark.parametrize(
    ("env_id", "kwargs", "action"),
    [(ENV_ID, {}, np.zeros(7)), (OPTIONS_ID, {"options": QUICK_OPTIONS}, 0)],
)
def test_steps_before_reset_and_after_the_end_raise_reset_needed(env_id, kwargs, action):
    env = gym.make(env_id, **kwargs).unwrapped
    with pytest.raises(ResetNeeded, match=r"before reset\(\)"):
        env.step(action)
    env.reset(seed=0)
    _put_block_in_its_slot(env)
    *_, terminated, truncated, info = env.step(action)
    assert terminated and not truncated and info["is_success"]
    with pytest.raises(ResetNeeded, match=r"after the episode ended.*call reset\(\)"):
        env.step(action)
    env.reset(seed=0)
    _make_unstable(env)
    *_, terminated, truncated, info = env.step(action)
    assert truncated and not terminated and info["sim_unstable"]
    with pytest.raises(ResetNeeded, match="after the episode ended"):
        env.step(action)
    env.reset(seed=0)
    *_, terminated, truncated, _ = env.step(action)
    assert not (terminated or truncated)
    env.close()


def test_vector_envs_reset_an_ended_episode_themselves():
    sb3 = DummyVecEnv([lambda: gym.make(ENV_ID)])
    sb3.reset()
    _put_block_in_its_slot(sb3.envs[0])
    _, _, dones, infos = sb3.step(np.zeros((1, 7)))
    assert dones[0] and infos[0]["is_success"] and "terminal_observation" in infos[0]
    _make_unstable(sb3.envs[0])
    _, _, dones, infos = sb3.step(np.zeros((1, 7)))
    assert dones[0] and infos[0]["sim_unstable"]
    _, _, dones, _ = sb3.step(np.zeros((1, 7)))
    assert not dones[0]
    sb3.close()

    vector = gym.vector.SyncVectorEnv([lambda: gym.make(ENV_ID)])
    vector.reset(seed=0)
    _put_block_in_its_slot(vector.envs[0])
    _, _, terminated, _, _ = vector.step(np.zeros((1, 7)))
    assert terminated[0]
    # Gymnasium's next-step autoreset: this step resets the env instead of stepping it
    _, _, terminated, truncated, _ = vector.step(np.zeros((1, 7)))
    assert not (terminated[0] or truncated[0])
    vector.step(np.zeros((1, 7)))
    vector.close()


@pytest.mark.slow
@pytest.mark.parametrize(
    ("env_id", "kwargs"), [(ENV_ID, {}), (OPTIONS_ID, {"options": QUICK_OPTIONS})]
)
def test_the_checkers_pass_through_gymnasium_s_wrappers(env_id, kwargs):
    """Gymnasium's checker on the made env (its wrappers: TimeLimit, OrderEnforcing, the passive
    checker), SB3's on the env itself (it calls ``compute_reward``, which wrappers do not
    forward)."""
    env = gym.make(env_id, **kwargs)
    check_env(env, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=False)
    env.close()
