"""The options environment: one step runs one option of the work cell to termination."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hybrid_env.envs.assembly import EnvSpecError, IiwaBlockAssemblyEnv
from hybrid_env.envs.options import Operator, OptionLibrary, SimulatedRobot, default_library_path
from hybrid_env.envs.rewards import REWARD_TYPES
from skills.options import OptionStatus

DEFAULT_OPTIONS: tuple[str, ...] = (
    "reach(home)",
    "reach(grasp)",
    "reach(assembly)",
    "fine(grasp)",
    "fine(place)",
    "gripper(open)",
    "gripper(close)",
    "move(up)",
)
CORRECTION_SCALE = np.array([0.02, 0.02, 0.02, 0.1])
"""Largest goal correction (dx, dy, dz in m, dyaw in rad) of the parameterised action."""
MAX_OPTION_TIME = 60.0
"""Longest an option may run (s of simulated time) before it is stopped and fails."""


class IiwaBlockAssemblyOptionsEnv(gym.Env[dict[str, np.ndarray], Any]):
    """KUKA LBR iiwa block assembly, one option per step (a semi-MDP).

    ## Description
    The low-level env (``hybrid_env/IiwaBlockAssembly-v0``) with its impedance controller at
    1 kHz, driven by the options of :mod:`hybrid_env.envs.options`: an action picks an option,
    which then runs to termination. This is the space in which the behaviour tree of the
    published system acts, and in which a policy can learn which option to run when.

    ## Action space
    ``Discrete(n_options)`` over ``options`` (default: reach(home), reach(grasp),
    reach(assembly), fine(grasp), fine(place), gripper(open), gripper(close), move(up)). With
    ``parameterised=True`` (for PPO and SAC, as in MAPLE and RAPS): ``Box(-1, 1, (n_options + 4,))``
    — the option with the highest score runs, and the last four entries are a correction of the
    fine options' perceived goal: dx, dy, dz (±2 cm) and dyaw (±0.1 rad about world z).

    ## Observation space
    The low-level env's ``Dict(observation (49,), achieved_goal (7,), desired_goal (7,))``.

    ## Rewards
    The low-level reward (``reward_type``), summed over the option's ticks (every
    ``library.tick`` seconds of simulated time).

    ## Episode end
    Terminated when the block is in its slot (5 mm, 5°, at rest, released). Truncated when the
    simulation becomes unstable and by the ``TimeLimit`` wrapper (``max_episode_steps`` = 30).

    ## Info
    ``option``, ``outcome`` (``"success"`` / ``"failure"``), ``reason``, ``duration_s`` (the
    option's simulated time), ``is_success`` and the low-level env's terms.

    ## Arguments
    The low-level env's arguments (``robot``, ``perception``, ``pick_offset``, ...), plus
    ``options`` (the option names), ``parameterised``, ``library`` (an option library file;
    default ``configs/options/<robot>.yaml``) and ``human_gripper`` (gripper commands wait for a
    simulated operator's signal, 0.5 to 2 s).

    ## Version history
    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array", "depth_array", "human"], "render_fps": 20}  # noqa: RUF012

    def __init__(
        self,
        options: tuple[str, ...] | list[str] = DEFAULT_OPTIONS,
        parameterised: bool = False,
        library: str | None = None,
        reward_type: str = "sparse",
        human_gripper: bool = False,
        **low_level: Any,
    ) -> None:
        if reward_type not in REWARD_TYPES:
            raise EnvSpecError(
                f"unknown reward_type {reward_type!r}; accepted: {', '.join(REWARD_TYPES)}"
            )
        self.low = IiwaBlockAssemblyEnv(reward_type=reward_type, **low_level)
        robot = self.low.scene.robot.name
        self.library = OptionLibrary.load(library or default_library_path(robot))
        self.options = tuple(options)
        if not self.options:
            raise EnvSpecError("options must name at least one option")
        self._robot: SimulatedRobot | None = None
        self.human_gripper = bool(human_gripper)
        self._check_names()
        self.parameterised = bool(parameterised)
        n = len(self.options)
        if self.parameterised:
            self.action_space: spaces.Space[Any] = spaces.Box(-1.0, 1.0, (n + 4,), np.float32)
        else:
            self.action_space = spaces.Discrete(n)
        self.observation_space = self.low.observation_space
        self.render_mode = self.low.render_mode
        self.model = self.low.model
        self.data = self.low.data

    def _check_names(self) -> None:
        probe = SimulatedRobot(self.low, self.library)
        try:
            self.low.reset(seed=0)
            for name in self.options:
                probe.option(name)
        finally:
            probe.close()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode of the low-level env and a fresh option provider."""
        super().reset(seed=seed)
        obs, info = self.low.reset(seed=seed)
        if self._robot is not None:
            self._robot.close()
        operator = Operator(np.random.default_rng([seed or 0, 1])) if self.human_gripper else None
        self._robot = SimulatedRobot(self.low, self.library, operator=operator)
        return obs, info

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Run the chosen option to termination."""
        assert self._robot is not None, "call reset() first"
        index, correction = self._decode(action)
        robot = self._robot
        robot.goal_correction = correction
        name = self.options[index]
        option = robot.option(name)
        start_time = float(self.data.time)
        result = option.can_start()
        if result.status is not OptionStatus.FAILURE:
            result = option.start()
        reward = 0.0
        limit = start_time + MAX_OPTION_TIME
        while not result.done:
            result = option.step()
            reward += self._tick_reward()
            if not result.done and self.data.time > limit:
                option.abort()
                result = type(result).failure(f"{name}: stopped after {MAX_OPTION_TIME} s")
        obs = self.low.observation()
        info = self.low.step_info(obs)
        success = robot.block_in_slot() and info["block_at_rest"]
        info.update(
            option=name,
            outcome=result.status.value,
            reason=result.reason,
            duration_s=float(self.data.time) - start_time,
            is_success=success,
        )
        truncated = self.low.sim_unstable
        info["sim_unstable"] = truncated
        return obs, reward, bool(success), bool(truncated), info

    def _tick_reward(self) -> float:
        obs = self.low.observation()
        info = self.low.step_info(obs)
        return float(self.low.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))

    def _decode(self, action: Any) -> tuple[int, np.ndarray]:
        if not self.parameterised:
            index = np.asarray(action)
            valid = index.shape == () and index.dtype.kind in "iu"
            if not valid or not 0 <= int(index) < len(self.options):
                raise ValueError(
                    f"action must be an option index in [0, {len(self.options) - 1}], "
                    f"got {action!r}"
                )
            return int(index), np.zeros(4)
        vector = np.asarray(action, dtype=float)
        if vector.shape != self.action_space.shape:
            raise ValueError(
                f"action must have shape {self.action_space.shape}, got {vector.shape}"
            )
        if not np.all(np.isfinite(vector)):
            raise ValueError(f"action contains NaN or infinite values: {vector}")
        vector = np.clip(vector, -1.0, 1.0)
        n = len(self.options)
        return int(np.argmax(vector[:n])), vector[n:] * CORRECTION_SCALE

    def render(self) -> Any:
        """Render the low-level env."""
        return self.low.render()

    def close(self) -> None:
        """Release the option provider and the low-level env."""
        if self._robot is not None:
            self._robot.close()
            self._robot = None
        self.low.close()
