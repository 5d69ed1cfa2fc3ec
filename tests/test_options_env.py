"""The options env: Gymnasium conventions, and one step equals running the option directly."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import hybrid_env  # noqa: F401  (registers the env ids)
from hybrid_env.envs.options import OptionLibrary, SimulatedRobot, default_library_path
from hybrid_env.envs.options_env import DEFAULT_OPTIONS

ENV_ID = "hybrid_env/IiwaBlockAssemblyOptions-v0"
QUICK_OPTIONS = ("gripper(open)", "gripper(close)", "move(up)")


@pytest.mark.slow
@pytest.mark.parametrize("parameterised", [False, True])
def test_gymnasium_and_sb3_env_checkers_pass(parameterised):
    env = gym.make(ENV_ID, options=QUICK_OPTIONS, parameterised=parameterised)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=False)
    env.close()


@pytest.mark.slow
def test_an_option_step_equals_running_the_option_in_the_low_level_env():
    options_env = gym.make(ENV_ID, perception="position_only", pick_offset=0.1).unwrapped
    options_env.reset(seed=4)
    for name in ("gripper(open)", "reach(grasp)", "fine(grasp)"):
        _, _, _, _, info = options_env.step(DEFAULT_OPTIONS.index(name))
        assert info["outcome"] == "success", info["reason"]
    low = gym.make("hybrid_env/IiwaBlockAssembly-v0", perception="position_only", pick_offset=0.1)
    low = low.unwrapped
    low.reset(seed=4)
    robot = SimulatedRobot(low, OptionLibrary.load(default_library_path("iiwa14")))
    for name in ("gripper(open)", "reach(grasp)", "fine(grasp)"):
        option = robot.option(name)
        assert option.can_start().status.value == "success"
        result = option.start()
        while not result.done:
            result = option.step()
    robot.close()
    np.testing.assert_allclose(options_env.data.qpos, low.data.qpos, atol=1e-9)
    assert options_env.data.time == pytest.approx(low.data.time)


def test_bad_actions_and_options_are_refused():
    env = gym.make(ENV_ID, options=QUICK_OPTIONS).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"option index in \[0, 2\]"):
        env.step(3)
    with pytest.raises(ValueError, match="unknown option"):
        gym.make(ENV_ID, options=("dance(now)",))
    parameterised = gym.make(ENV_ID, options=QUICK_OPTIONS, parameterised=True).unwrapped
    parameterised.reset(seed=0)
    with pytest.raises(ValueError, match="NaN or infinite"):
        parameterised.step(np.full(7, np.nan, dtype=np.float32))
