"""The options env: Gymnasium conventions, and one step equals running the option directly."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import hybrid_env  # noqa: F401  (registers the env ids)
from hybrid_env.envs.options_env import DEFAULT_OPTIONS
from hybrid_env.options import OptionLibrary, SimulatedRobot, default_library_path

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


def test_options_that_cannot_start_fail_at_once_and_the_stage_observation_says_which():
    env = gym.make(ENV_ID, perception="position_only").unwrapped
    obs, _ = env.reset(seed=1)
    stage = obs["stage"]
    assert stage.shape == (12 + len(DEFAULT_OPTIONS),) and stage[0] == 0.0 and stage[2] == 0.0
    tcp = env.data.site_xpos[env.low.scene.tcp_site]
    np.testing.assert_allclose(stage[3:6], tcp)
    np.testing.assert_allclose(stage[6:9], env.low.perceive("block").position - tcp)
    available = dict(zip(DEFAULT_OPTIONS, stage[12:], strict=True))
    reasons = {
        "fine(grasp)": "needs an open, empty gripper",
        "fine(place)": "needs the block held",
        "reach(assembly)": "no block is held",
        "gripper(close)": "already closed",
        "move(up)": "no block on the table nor the slot within reach",
    }
    for name, reason in reasons.items():
        assert available[name] == 0.0
        _, reward, _, _, info = env.step(DEFAULT_OPTIONS.index(name))
        assert not info["started"] and info["outcome"] == "failure" and reason in info["reason"]
        assert info["duration_s"] == 0.0 and env.data.time == 0.0 and reward == 0.0
    assert available["reach(grasp)"] == available["gripper(open)"] == 1.0
    obs, _, _, _, info = env.step(DEFAULT_OPTIONS.index("gripper(open)"))
    assert info["started"] and obs["stage"][0] == 1.0 and obs["stage"][1] > 0.12
    available = dict(zip(DEFAULT_OPTIONS, obs["stage"][12:], strict=True))
    assert available["gripper(open)"] == 0.0  # open already: available, it would do nothing
    assert available["gripper(close)"] == 0.0 and available["reach(grasp)"] == 1.0
    _, _, _, _, info = env.step(DEFAULT_OPTIONS.index("gripper(close)"))
    assert "out of reach" in info["reason"]  # the block is 0.8 m away
    _, _, _, _, info = env.step(DEFAULT_OPTIONS.index("fine(grasp)"))
    assert "m from the goal, beyond the 0.60 m" in info["reason"]
    env.close()


def test_masking_runs_the_best_option_that_may_start():
    env = gym.make(ENV_ID, options=QUICK_OPTIONS, parameterised=True, mask_unavailable=True)
    env = env.unwrapped
    env.reset(seed=0)
    action = np.array([-0.5, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0], dtype=np.float32)
    _, _, _, _, info = env.step(action)  # gripper(close) scores highest but is closed already
    assert info["option"] == "gripper(open)" and info["started"]
    env.close()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"correction_scale": (0.02, 0.02, -0.01, 0.1)}, "correction_scale must be four"),
        ({"corrected_options": ["fine(grasp)"]}, r"corrected_options \['fine\(grasp\)'\]"),
        ({"mask_unavailable": True}, "mask_unavailable needs parameterised=True"),
        ({"reward_type": "shaped"}, "accepted: sparse, dense, stage"),
        ({"max_option_time": 0.0}, "max_option_time must be a positive number"),
    ],
)
def test_bad_option_env_arguments_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gym.make(ENV_ID, options=QUICK_OPTIONS, **kwargs)


@pytest.mark.slow
def test_the_stage_reward_pays_an_aimed_grasp_and_the_correction_aims_it():
    """A 5.1 cm perception bias, compensated by the grasp's goal correction."""
    options = ("gripper(open)", "reach(grasp)", "fine(grasp)", "gripper(close)", "move(up)")
    env = gym.make(
        ENV_ID,
        options=options,
        parameterised=True,
        perception="position_only",
        perception_bias=(0.04, -0.032, 0.0),
        correction_scale=(0.05, 0.05, 0.0, 0.0),
        reward_type="stage",
    ).unwrapped
    env.reset(seed=2)
    potential: dict[str, float] = {}
    phi = 0.0
    for index, name in enumerate(options):
        action = np.full(len(options) + 4, -1.0, dtype=np.float32)
        action[index] = 1.0
        action[len(options) :] = (-0.8, 0.64, 0.0, 0.0)  # -bias / scale
        obs, reward, _, _, info = env.step(action)
        assert info["outcome"] == "success", info["reason"]
        terms = ("reward_progress", "reward_success", "reward_time", "reward_decision")
        assert reward == pytest.approx(sum(info[term] for term in terms))
        assert info["reward_time"] == pytest.approx(-0.01 * info["duration_s"])
        phi += info["reward_progress"]
        potential[name] = phi
    assert potential["gripper(open)"] == 0.0  # at home, 0.85 m from the block
    assert 0.0 < potential["reach(grasp)"] < 0.25  # 10 to 25 cm above the grasp point
    assert potential["fine(grasp)"] > 0.7  # at the true grasp point: Φ = 0.75
    assert potential["move(up)"] == pytest.approx(1.0)  # grasped, 1.2 m from the slot
    assert obs["stage"][2] == 1.0  # grasped
    env.close()
