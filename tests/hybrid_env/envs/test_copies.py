"""Copies of the envs: the low-level env's step exactly as the original, the options env refuses."""

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded

import hybrid_env  # noqa: F401  (registers the env ids)
from hybrid_env.control import GravityCompensation
from hybrid_env.envs.copies import EnvCopyError
from hybrid_env.envs.oracle import ScriptedOracle

ENV_ID = "hybrid_env/IiwaBlockAssembly-v0"
OPTIONS_ID = "hybrid_env/IiwaBlockAssemblyOptions-v0"
TOLERANCE = 1e-12
"""Largest difference between a copy and the original (observations, torques, rewards)."""
KWARGS = {
    "perception": "position_only",
    "perception_noise": 0.003,
    "pick_offset": 0.05,
    "place_offset": 0.05,
    "impedance_mode": "variable",
}


def _copies(env: gym.Env) -> list[gym.Env]:
    """A deep copy and a pickled copy of ``env`` (wrappers and all) and a ``copy.copy`` of the
    unwrapped env (a shallow copy of a wrapper would share the env it wraps)."""
    return [copy.deepcopy(env), pickle.loads(pickle.dumps(env)), copy.copy(env.unwrapped)]


def _assert_same_steps(envs: list[gym.Env], actions: list[np.ndarray]) -> None:
    """Every env steps as the first: observations, rewards, flags, info and torques."""
    for action in actions:
        results = [env.step(action) for env in envs]
        first_obs, first_reward, *first_flags, first_info = results[0]
        torque = envs[0].unwrapped.controller.last_torque
        for env, (obs, reward, *flags, info) in zip(envs[1:], results[1:], strict=True):
            for key, value in first_obs.items():
                assert np.max(np.abs(obs[key] - value)) <= TOLERANCE, key
            assert abs(reward - first_reward) <= TOLERANCE and flags == first_flags
            assert info.keys() == first_info.keys()
            gap = np.abs(env.unwrapped.controller.last_torque - torque)
            assert np.max(gap) <= TOLERANCE


def test_deepcopy_pickle_and_copy_step_exactly_as_the_original():
    env = gym.make(ENV_ID, **KWARGS)
    env.reset(seed=3)
    rng = np.random.default_rng(1)
    for _ in range(4):
        env.step(rng.uniform(-1.0, 1.0, 19))
    copies = _copies(env)
    assert all(type(clone.unwrapped) is type(env.unwrapped) for clone in copies)
    assert all(clone.unwrapped.data is not env.unwrapped.data for clone in copies)
    _assert_same_steps([env, *copies], [rng.uniform(-1.0, 1.0, 19) for _ in range(12)])
    # the random generator and the spaces' generators come along too
    resets = [e.reset()[0]["observation"] for e in (env, *copies)]
    assert all(np.array_equal(resets[0], other) for other in resets[1:])
    env.action_space.seed(7)
    samples = [e.action_space.sample() for e in _copies(env)]
    expected = env.action_space.sample()
    assert all(np.array_equal(sample, expected) for sample in samples)


@pytest.mark.slow
def test_a_copy_taken_while_the_gripper_touches_the_block_grasps_it_as_the_original():
    env = gym.make(ENV_ID).unwrapped
    env.reset(seed=0)
    oracle = ScriptedOracle(env)
    while not env.touching_gripper(0):
        env.step(oracle.act())
    assert env.data.ncon > 0
    copies = _copies(env)
    for _ in range(40):
        _assert_same_steps([env, *copies], [oracle.act()])
    assert all(clone.touching_gripper(0) == env.touching_gripper(0) for clone in copies)


def test_a_copy_watches_its_own_simulation():
    env = gym.make(ENV_ID).unwrapped
    env.reset(seed=0)
    clone = copy.deepcopy(env)
    clone.data.qvel[:] = 1e12
    *_, terminated, truncated, info = clone.step(np.zeros(7))
    assert truncated and not terminated and info["sim_unstable"] and clone.sim_unstable
    *_, truncated, info = env.step(np.zeros(7))
    assert not truncated and not info["sim_unstable"] and not env.sim_unstable
    with pytest.raises(ResetNeeded):
        clone.step(np.zeros(7))
    env.step(np.zeros(7))  # the original's episode goes on


def test_a_copy_of_an_env_never_reset_needs_a_reset_and_then_matches():
    env = gym.make(ENV_ID, **KWARGS).unwrapped
    clone = copy.deepcopy(env)
    with pytest.raises(ResetNeeded, match="before reset"):
        clone.step(np.zeros(19))
    first, second = env.reset(seed=11)[0], clone.reset(seed=11)[0]
    for key, value in first.items():
        np.testing.assert_array_equal(second[key], value)


def test_a_copy_is_refused_while_the_loop_runs_another_controller():
    env = gym.make(ENV_ID).unwrapped
    env.reset(seed=0)
    robot = env.scene.robot
    env.loop.switch(GravityCompensation(robot.model), env.data)
    for attempt in (copy.deepcopy, pickle.dumps):
        with pytest.raises(EnvCopyError, match=r"GravityCompensation.*switch back"):
            attempt(env)
    env.loop.switch(env.controller, env.data)
    copy.deepcopy(env)


@pytest.mark.parametrize("reset", [False, True])
def test_the_options_env_refuses_copies_and_says_what_to_do_instead(reset):
    env = gym.make(OPTIONS_ID, options=("gripper(open)", "gripper(close)"))
    if reset:
        env.reset(seed=0)
    for attempt in (copy.deepcopy, pickle.dumps, lambda wrapped: copy.copy(wrapped.unwrapped)):
        with pytest.raises(EnvCopyError) as refused:
            attempt(env)
        assert isinstance(refused.value, TypeError)
        assert "cannot be copied or pickled" in str(refused.value)
        assert "OMPL" in str(refused.value) and "same arguments" in str(refused.value)
    low = copy.deepcopy(env.unwrapped.low)
    assert low.data is not env.unwrapped.low.data
    env.close()
