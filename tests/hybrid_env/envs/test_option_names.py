"""The options env's option names are checked at construction against its option library."""

import gymnasium as gym
import pytest

import hybrid_env  # noqa: F401  (registers the env ids)
from hybrid_env.envs.arguments import EnvSpecError
from hybrid_env.envs.options_env import FIXED_OPTIONS, served_options
from hybrid_env.options import OptionLibrary, ReachOption, SimulatedRobot, default_library_path

OPTIONS_ID = "hybrid_env/IiwaBlockAssemblyOptions-v0"


@pytest.mark.parametrize("bad", ["reach(nosuch)", "fine(wave)", "gripper(half)", "dance"])
def test_an_unknown_option_is_refused_with_the_names_the_library_serves(bad):
    library = OptionLibrary.load(default_library_path("iiwa14"))
    with pytest.raises(EnvSpecError) as refused:
        gym.make(OPTIONS_ID, options=["gripper(open)", bad])
    message = str(refused.value)
    assert isinstance(refused.value, ValueError)
    assert message.startswith(f"unknown option {bad!r} in options; accepted (iiwa14 library): ")
    accepted = message.split("library): ")[1].split(", ")
    assert accepted == list(served_options(library))
    assert {"reach(home)", "reach(grasp)", "fine(grasp)", "fine(place)"} <= set(accepted)


def test_every_served_option_is_made_by_the_simulated_robot():
    env = gym.make(OPTIONS_ID).unwrapped
    env.reset(seed=0)
    names = served_options(env.library)
    assert set(FIXED_OPTIONS) < set(names) and len(set(names)) == len(names)
    robot = SimulatedRobot(env.low, env.library)
    try:
        for name in names:
            option = robot.option(name)
            if name.startswith("reach("):
                assert isinstance(option, ReachOption) and option.goal is not None, name
    finally:
        robot.close()
    every = gym.make(OPTIONS_ID, options=names).unwrapped
    assert every.options == names and every.action_space.n == len(names)
    env.close()
    every.close()
