"""The options environment: one step runs one option of the work cell to termination."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from hybrid_env.envs.arguments import EnvSpecError
from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
from hybrid_env.envs.copies import EnvCopyError
from hybrid_env.envs.episode import EpisodeGuard
from hybrid_env.envs.option_actions import (
    check_correction_scale,
    decode_option_action,
    option_action_space,
)
from hybrid_env.envs.options_stage import (
    STAGE_SIZE,
    option_available,
    stage_potential,
    stage_reward_terms,
    stage_vector,
)
from hybrid_env.envs.rewards import REWARD_TYPES
from hybrid_env.options import (
    Operator,
    OptionLibrary,
    SimulatedRobot,
    TrajectoryLog,
    default_library_path,
)
from hybrid_env.options.library import TARGETS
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
"""Default largest goal correction (dx, dy, dz in m, dyaw in rad) of the parameterised action."""
MAX_OPTION_TIME = 60.0
"""Default longest time (s, simulated) an option may run before it is stopped and fails."""
OPTION_REWARD_TYPES: tuple[str, ...] = (*REWARD_TYPES, "stage")
"""Accepted ``reward_type`` values: the low-level env's and ``stage``."""
FIXED_OPTIONS: tuple[str, ...] = (
    "gripper(open)",
    "gripper(close)",
    "move(up)",
    *(f"{kind}({target})" for kind in ("reach_pose", "approach") for target in TARGETS),
)
"""The options every library serves, besides its configurations' reaches and its fine skills."""


def served_options(library: OptionLibrary) -> tuple[str, ...]:
    """Every option name ``library`` serves: ``reach(<configuration>)`` for each stored
    configuration, ``fine(<skill>)`` for each fine skill, then :data:`FIXED_OPTIONS`."""
    reaches = tuple(f"reach({name})" for name in library.store.names())
    return (*reaches, *(f"fine({name})" for name in library.fine), *FIXED_OPTIONS)


class IiwaBlockAssemblyOptionsEnv(gym.Env[dict[str, np.ndarray], Any]):
    """KUKA LBR iiwa block assembly, one option per step (a semi-MDP).

    ## Description
    The low-level env (``hybrid_env/IiwaBlockAssembly-v0``) with its impedance controller at
    1 kHz, driven by the options of :mod:`hybrid_env.options`: an action picks an option,
    which then runs to termination. This is the space in which the behaviour tree of the
    published system acts, and in which a policy can learn which option to run when.

    An option whose initiation condition does not hold (``can_start`` in
    :mod:`hybrid_env.options`: ``fine(place)`` without the block held, ``fine(grasp)``
    with the gripper closed or farther than its demonstration generalises, ``reach(assembly)``
    with an empty hand, ``gripper(close)`` when closed or with the perceived block out of the
    hand's reach, ``move(up)`` away from the perceived block and slot) fails at once, taking no
    simulated time; a reach to where the arm already is succeeds at once.

    ## Action space
    ``Discrete(n_options)`` over ``options`` (default: reach(home), reach(grasp),
    reach(assembly), fine(grasp), fine(place), gripper(open), gripper(close), move(up)). With
    ``parameterised=True`` (for PPO and SAC, as in MAPLE and RAPS): ``Box(-1, 1, (n_options + 4,))``
    — the option with the highest score runs, and the last four entries are a correction of the
    fine options' perceived goal, world frame: dx, dy, dz and dyaw about z, each scaled by
    ``correction_scale`` (default ±2 cm, ±2 cm, ±2 cm, ±0.1 rad; 0 switches an entry off). The
    correction applies to the options in ``corrected_options`` (default: every fine option), for
    the step that runs them only. With ``mask_unavailable=True`` the highest-scoring option
    among the available ones runs (invalid-action masking; the ``stage`` observation says which
    are available), so that no decision is spent on an option that cannot start or would do
    nothing.

    ## Observation space
    The low-level env's ``Dict(observation (49,), achieved_goal (7,), desired_goal (7,))`` (and
    its ``rgbd`` image with ``observation_mode="rgbd"``, :mod:`hybrid_env.envs.images`) plus
    ``stage`` (``12 + n_options``,), float64, what an option policy needs to know of the task's
    stage; it holds positions only, so it reads the same under exact and position-only
    perception:

    | index | stage |
    | --- | --- |
    | 0 | the gripper's last command was to open (1) or to close (0) |
    | 1 | finger opening (m) |
    | 2 | the block is grasped (lifted off the table and touching the gripper): 1, else 0 |
    | 3-5 | TCP position (m, world) |
    | 6-8 | perceived block position minus the TCP position (m, world) |
    | 9-11 | perceived slot position minus the TCP position (m, world) |
    | 12.. | 1 where ``options[i]`` is available: its initiation condition holds and its effect |
    |      | does not hold already (an open gripper is not opened again, nor a reach started |
    |      | where it ends), else 0 |

    ## Rewards
    ``sparse`` and ``dense``: the low-level reward (``reward_type``), summed over the option's
    ticks (every ``library.tick`` seconds of simulated time). ``stage``: a potential-based
    progress reward per option step, ``Φ(s') − Φ(s)`` with ``Φ`` = 2 while the block's pose is
    within 5 mm and 5° of its slot (held or not); else, while it is grasped,
    1 + max(0, 1 − d / 0.5 m) for the block's distance d to its slot; else
    0.25 · max(0, 1 − e / 0.3 m) + 0.5 · max(0, 1 − e / 0.1 m) for the TCP's distance e to
    the block's true grasp point, at least 0.75 while the closed hand touches the block. Plus 2
    on the step that ends the episode with the block placed (released, at rest), minus 0.01
    per simulated second and 0.02 per decision. A block that is dropped gives back its
    potential, so only placing it pays; the approach terms tell how well a grasp was aimed
    (the simulator knows the true block pose, the policy only its perception). ``info`` holds
    the terms: ``reward_progress``, ``reward_success``, ``reward_time``, ``reward_decision``.

    ## Episode end
    Terminated when the block is in its slot (5 mm, 5°, at rest, released), or when the safety
    controller stopped the robot (``info["safety_stop"]``, the reason; the option failed with
    it) in a stable simulation. Truncated when the simulation becomes unstable and by the
    ``TimeLimit`` wrapper (``max_episode_steps`` = 30). A step before the first reset or after
    the episode ended raises ``gymnasium.error.ResetNeeded``.

    ## Rendering
    As the low-level env's; ``human`` shows the options as they run, a frame every
    ``1 / render_fps`` s of simulated time, paced to real time. When the user closes the
    window, the step returns ``truncated=True`` with ``info["window_closed"] = True``.

    ## Copies
    Refused: ``copy.deepcopy``, ``copy.copy`` and pickle raise
    :class:`~hybrid_env.envs.copies.EnvCopyError`. The reach options plan with OMPL, whose
    random generator is one per process, so no copy could plan as the original does. Make
    another env with the same arguments and seed instead (the low-level env ``low`` copies
    faithfully).

    ## Info
    ``option``, ``outcome`` (``"success"`` / ``"failure"``), ``reason``, ``started`` (whether
    its initiation condition held), ``duration_s`` (the option's simulated time),
    ``is_success`` and the low-level env's terms.

    ## Arguments
    The low-level env's arguments (``robot``, ``perception``, ``pick_offset``, ...), plus
    ``options`` (the option names, each one of :func:`served_options`), ``parameterised``,
    ``correction_scale`` (4,), ``corrected_options`` (option names), ``mask_unavailable``
    (parameterised actions only),
    ``max_option_time`` (s of simulated time after which a running option is stopped and
    fails; default 60), ``reward_type`` ("sparse" | "dense" | "stage"),
    ``library`` (an option library file; default ``configs/options/<robot>.yaml``) and
    ``human_gripper`` (gripper commands wait for a simulated operator's signal, 0.5 to 2 s).

    ## Version history
    * v0: initial version; the ``stage`` observation and reward, initiation conditions,
      ``correction_scale``, ``corrected_options``, ``mask_unavailable`` and
      ``max_option_time`` added within v0.
    """

    metadata = {"render_modes": ["rgb_array", "depth_array", "human"], "render_fps": 20}  # noqa: RUF012

    def __init__(
        self,
        options: tuple[str, ...] | list[str] = DEFAULT_OPTIONS,
        parameterised: bool = False,
        correction_scale: tuple[float, float, float, float] | list[float] = tuple(CORRECTION_SCALE),
        corrected_options: tuple[str, ...] | list[str] | None = None,
        mask_unavailable: bool = False,
        max_option_time: float = MAX_OPTION_TIME,
        library: str | None = None,
        reward_type: str = "sparse",
        human_gripper: bool = False,
        **low_level: Any,
    ) -> None:
        if reward_type not in OPTION_REWARD_TYPES:
            raise EnvSpecError(
                f"unknown reward_type {reward_type!r}; accepted: {', '.join(OPTION_REWARD_TYPES)}"
            )
        self.reward_type = reward_type
        if not np.isfinite(max_option_time) or max_option_time <= 0:
            raise EnvSpecError(
                f"max_option_time must be a positive number of seconds, got {max_option_time!r}"
            )
        self.max_option_time = float(max_option_time)
        low_reward = "sparse" if reward_type == "stage" else reward_type
        self.low = IiwaBlockAssemblyEnv(reward_type=low_reward, **low_level)
        robot = self.low.scene.robot.name
        self.library = OptionLibrary.load(library or default_library_path(robot))
        self.options = tuple(options)
        if not self.options:
            raise EnvSpecError("options must name at least one option")
        self._robot: SimulatedRobot | None = None
        self._episode = EpisodeGuard()
        self.human_gripper = bool(human_gripper)
        self._check_names()
        self.parameterised = bool(parameterised)
        self.correction_scale = check_correction_scale(correction_scale)
        fine = tuple(name for name in self.options if name.startswith("fine("))
        self.corrected_options = fine if corrected_options is None else tuple(corrected_options)
        unknown = sorted(set(self.corrected_options) - set(self.options))
        if unknown:
            raise EnvSpecError(
                f"corrected_options {unknown} are not among the options {list(self.options)}"
            )
        n = len(self.options)
        self.mask_unavailable = bool(mask_unavailable)
        if self.mask_unavailable and not self.parameterised:
            raise EnvSpecError("mask_unavailable needs parameterised=True (option scores)")
        self._available = np.ones(n, dtype=bool)
        self.action_space: spaces.Space[Any] = option_action_space(n, self.parameterised)
        self.observation_space = spaces.Dict(
            {
                **self.low.observation_space.spaces,
                "stage": spaces.Box(-np.inf, np.inf, (STAGE_SIZE + n,), np.float64),
            }
        )
        self.render_mode = self.low.render_mode
        self.metadata = {**self.metadata, "render_fps": self.low.metadata["render_fps"]}
        self._next_frame = 0.0
        self.model = self.low.model
        self.data = self.low.data

    def __deepcopy__(self, memo: dict[int, Any]) -> Any:
        raise self._copy_refused()

    def __reduce__(self) -> tuple[Any, ...]:
        raise self._copy_refused()

    def _copy_refused(self) -> EnvCopyError:
        return EnvCopyError(
            f"{type(self).__name__} cannot be copied or pickled: its reach options plan with "
            "OMPL, whose random generator is one per process, so no copy could plan as the "
            "original does; make another env with the same arguments instead "
            "(gymnasium.make(env.spec.id, **env.spec.kwargs)), reset it with the same seed and "
            "replay the actions (env.low, the low-level env, copies faithfully)"
        )

    def _check_names(self) -> None:
        served = served_options(self.library)
        for name in self.options:
            if name not in served:
                raise EnvSpecError(
                    f"unknown option {name!r} in options; accepted ({self.library.robot} "
                    f"library): {', '.join(served)}"
                )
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
        _, info = self.low.reset(seed=seed)
        if self._robot is not None:
            self._robot.close()
        operator = Operator(np.random.default_rng([seed or 0, 1])) if self.human_gripper else None
        on_step = self._show if self.render_mode == "human" else None
        self._robot = SimulatedRobot(self.low, self.library, on_step=on_step, operator=operator)
        self._next_frame = float(self.data.time) + 1.0 / self.metadata["render_fps"]
        self._episode.start()
        return self._observation(), info

    def _show(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Called every 10 ms of simulated time during options, in human mode: a frame every
        ``1 / render_fps`` s of simulated time (the viewer paces it to real time)."""
        if data.time >= self._next_frame:
            self._next_frame += 1.0 / self.metadata["render_fps"]
            self.low.render()

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Run the chosen option to termination.

        Raises:
            ResetNeeded: before the first reset or after the episode ended.
            ValueError: an action outside the action space.
        """
        self._episode.check_step()
        assert self._robot is not None
        mask = self._available if self.mask_unavailable else None
        index, correction = decode_option_action(
            action, len(self.options), self.parameterised, self.correction_scale, mask
        )
        robot = self._robot
        name = self.options[index]
        if name in self.corrected_options:
            robot.goal_correction = correction
        potential = stage_potential(robot)
        option = robot.option(name)
        start_time = float(self.data.time)
        result = option.can_start()
        started = result.status is not OptionStatus.FAILURE
        if started:
            result = option.start()
        reward = 0.0
        limit = start_time + self.max_option_time
        while not result.done:
            result = option.step()
            if self.reward_type != "stage":
                reward += self._tick_reward()
            if not result.done and self.data.time > limit:
                option.abort()
                result = type(result).failure(f"{name}: stopped after {self.max_option_time} s")
        robot.goal_correction = np.zeros(4)
        obs = self._observation()
        info = self.low.step_info(obs)
        success = robot.block_in_slot() and info["block_at_rest"]
        duration = float(self.data.time) - start_time
        info.update(
            option=name,
            outcome=result.status.value,
            reason=result.reason,
            started=started,
            duration_s=duration,
            is_success=success,
        )
        if self.reward_type == "stage":
            terms = stage_reward_terms(stage_potential(robot) - potential, success, duration)
            info.update(terms)
            reward = float(sum(terms.values()))
        truncated = self.low.sim_unstable
        info["sim_unstable"] = truncated
        if self.render_mode == "human":
            info["window_closed"] = self.low.renderer.closed_by_user()
            truncated = truncated or info["window_closed"]
        # an unstable simulation truncates: a safety stop it set off is not the robot's
        terminated = bool(success or (info["safety_stop"] and not self.low.sim_unstable))
        self._episode.finish(terminated, truncated)
        return obs, reward, terminated, bool(truncated), info

    def _observation(self) -> dict[str, np.ndarray]:
        """The low-level observation plus ``stage`` (see the class documentation)."""
        assert self._robot is not None
        robot = self._robot
        obs = self.low.observation()
        self._available = np.array([option_available(robot, name) for name in self.options])
        return {**obs, "stage": stage_vector(robot, self._available)}

    def _tick_reward(self) -> float:
        obs = self.low.observation()
        info = self.low.step_info(obs)
        return float(self.low.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))

    @property
    def trajectory(self) -> TrajectoryLog:
        """The TCP path of the episode so far (every 10 ms) with the kind of option that drove
        each point."""
        assert self._robot is not None, "call reset() first"
        return self._robot.log

    def render(self) -> Any:
        """Render the low-level env."""
        return self.low.render()

    def close(self) -> None:
        """Release the option provider and the low-level env."""
        if self._robot is not None:
            self._robot.close()
            self._robot = None
        self.low.close()
