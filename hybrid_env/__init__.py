"""The simulator side of hybrid-assembly: robot models, work cell, control and the envs.

Importing the package registers the Gymnasium env ids (by entry-point string, so nothing heavy
is imported until an env is made):

- ``hybrid_env/IiwaBlockAssembly-v0``: low-level impedance-reference actions at 20 Hz;
- ``hybrid_env/IiwaBlockAssemblyOptions-v0``: one step runs one option (reach, fine, gripper)
  to termination.
"""

from gymnasium.envs.registration import register

register(
    id="hybrid_env/IiwaBlockAssembly-v0",
    entry_point="hybrid_env.envs.assembly:IiwaBlockAssemblyEnv",
    max_episode_steps=800,
)

register(
    id="hybrid_env/IiwaBlockAssemblyOptions-v0",
    entry_point="hybrid_env.envs.options_env:IiwaBlockAssemblyOptionsEnv",
    max_episode_steps=30,
)
