"""The options environment: one step runs one option of the work cell to termination."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hybrid_env.envs.arguments import EnvSpecError
from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
from hybrid_env.envs.options import (
    Operator,
    OptionLibrary,
    ReachOption,
    SimulatedRobot,
    TrajectoryLog,
    default_library_path,
    gripper_commanded_open,
)
from hybrid_env.envs.rewards import (
    ORIENTATION_TOLERANCE,
    POSITION_TOLERANCE,
    REWARD_TYPES,
    pose_errors,
)
from hybrid_env.fine import tcp_pose
from hybrid_env.grasping import grasp_tcp_in_block
from skills import spatial as quat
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
APPROACH_TERMS: tuple[tuple[float, float], ...] = ((0.25, 0.3), (0.5, 0.1))
"""The ``stage`` reward's potential before the grasp: for each (weight, range m), weight ·
max(0, 1 − e / range) for the TCP's distance e to the block's true grasp point; a broad term
that leads the hand to the block and a sharp one that tells how well a grasp is aimed."""
STAGE_CLOSED = 0.75
"""Least potential of the ``stage`` reward while the closed hand touches the block (not lifted
yet): closing on the block keeps the approach's full potential."""
STAGE_GRASPED = 1.0
"""Potential of the ``stage`` reward while the block is grasped."""
STAGE_TRANSPORT = 1.0
"""Largest extra potential of a grasped block, reached at its slot (linear in the distance)."""
TRANSPORT_RANGE = 0.5
"""Distance (m) from its slot beyond which a grasped block earns no transport potential."""
STAGE_IN_SLOT = 2.0
"""Potential of the ``stage`` reward while the block's pose is within 5 mm and 5° of its slot."""
SUCCESS_BONUS = 2.0
"""``stage`` reward of the step that ends the episode with the block placed and at rest."""
TIME_COST = 0.01
"""``stage`` reward per second of simulated time."""
DECISION_COST = 0.02
"""``stage`` reward per option chosen, whether it could start or not."""
STAGE_SIZE = 12
"""Entries of the ``stage`` observation before the option availabilities."""


class IiwaBlockAssemblyOptionsEnv(gym.Env[dict[str, np.ndarray], Any]):
    """KUKA LBR iiwa block assembly, one option per step (a semi-MDP).

    ## Description
    The low-level env (``hybrid_env/IiwaBlockAssembly-v0``) with its impedance controller at
    1 kHz, driven by the options of :mod:`hybrid_env.envs.options`: an action picks an option,
    which then runs to termination. This is the space in which the behaviour tree of the
    published system acts, and in which a policy can learn which option to run when.

    An option whose initiation condition does not hold (``can_start`` in
    :mod:`hybrid_env.envs.options`: ``fine(place)`` without the block held, ``fine(grasp)``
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
    The low-level env's ``Dict(observation (49,), achieved_goal (7,), desired_goal (7,))`` plus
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
    Terminated when the block is in its slot (5 mm, 5°, at rest, released). Truncated when the
    simulation becomes unstable and by the ``TimeLimit`` wrapper (``max_episode_steps`` = 30).

    ## Info
    ``option``, ``outcome`` (``"success"`` / ``"failure"``), ``reason``, ``started`` (whether
    its initiation condition held), ``duration_s`` (the option's simulated time),
    ``is_success`` and the low-level env's terms.

    ## Arguments
    The low-level env's arguments (``robot``, ``perception``, ``pick_offset``, ...), plus
    ``options`` (the option names), ``parameterised``, ``correction_scale`` (4,),
    ``corrected_options`` (option names), ``mask_unavailable`` (parameterised actions only),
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
        self.human_gripper = bool(human_gripper)
        self._check_names()
        self.parameterised = bool(parameterised)
        self.correction_scale = self._check_scale(correction_scale)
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
        if self.parameterised:
            self.action_space: spaces.Space[Any] = spaces.Box(-1.0, 1.0, (n + 4,), np.float32)
        else:
            self.action_space = spaces.Discrete(n)
        self.observation_space = spaces.Dict(
            {
                **self.low.observation_space.spaces,
                "stage": spaces.Box(-np.inf, np.inf, (STAGE_SIZE + n,), np.float64),
            }
        )
        self.render_mode = self.low.render_mode
        self.model = self.low.model
        self.data = self.low.data

    @staticmethod
    def _check_scale(scale: Any) -> np.ndarray:
        array = np.asarray(scale, dtype=float)
        if array.shape != (4,) or not np.all(np.isfinite(array)) or np.any(array < 0.0):
            raise EnvSpecError(
                f"correction_scale must be four finite numbers >= 0 (dx, dy, dz in m, dyaw in "
                f"rad), got {scale!r}"
            )
        return array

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
        _, info = self.low.reset(seed=seed)
        if self._robot is not None:
            self._robot.close()
        operator = Operator(np.random.default_rng([seed or 0, 1])) if self.human_gripper else None
        self._robot = SimulatedRobot(self.low, self.library, operator=operator)
        return self._observation(), info

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Run the chosen option to termination."""
        assert self._robot is not None, "call reset() first"
        index, correction = self._decode(action)
        robot = self._robot
        name = self.options[index]
        if name in self.corrected_options:
            robot.goal_correction = correction
        potential = self._potential()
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
            terms = {
                "reward_progress": self._potential() - potential,
                "reward_success": SUCCESS_BONUS * float(success),
                "reward_time": -TIME_COST * duration,
                "reward_decision": -DECISION_COST,
            }
            info.update(terms)
            reward = float(sum(terms.values()))
        truncated = self.low.sim_unstable
        info["sim_unstable"] = truncated
        return obs, reward, bool(success), bool(truncated), info

    def _potential(self) -> float:
        """Φ of the ``stage`` reward now (see the class documentation)."""
        assert self._robot is not None
        obs = self.low.observation()
        distance, angle = pose_errors(obs["achieved_goal"], obs["desired_goal"])
        if distance < POSITION_TOLERANCE and angle < ORIENTATION_TOLERANCE:
            return STAGE_IN_SLOT
        robot = self._robot
        if robot.block_grasped():
            transport = max(0.0, 1.0 - float(distance) / TRANSPORT_RANGE)
            return STAGE_GRASPED + STAGE_TRANSPORT * transport
        block = self.low.current_block
        grasp, _ = grasp_tcp_in_block(self.low.scene, block)
        aim = obs["achieved_goal"][:3] + quat.rotate(obs["achieved_goal"][3:], grasp)
        error = float(np.linalg.norm(self.data.site_xpos[self.low.scene.tcp_site] - aim))
        approach = sum(weight * max(0.0, 1.0 - error / reach) for weight, reach in APPROACH_TERMS)
        closed_on_block = self.low.touching_gripper(block) and not gripper_commanded_open(robot)
        return max(approach, STAGE_CLOSED) if closed_on_block else approach

    def _observation(self) -> dict[str, np.ndarray]:
        """The low-level observation plus ``stage`` (see the class documentation)."""
        assert self._robot is not None
        robot = self._robot
        obs = self.low.observation()
        tcp, _ = tcp_pose(robot)
        self._available = np.array([self._is_available(name) for name in self.options])
        stage = np.concatenate(
            [
                [
                    float(gripper_commanded_open(robot)),
                    float(self.data.qpos[self.low.scene.finger_qpos]),
                    float(robot.block_grasped()),
                ],
                tcp,
                self.low.perceive("block").position - tcp,
                self.low.perceive("slot").position - tcp,
                self._available.astype(float),
            ]
        )
        return {**obs, "stage": stage}

    def _is_available(self, name: str) -> bool:
        """Whether option ``name`` may start now and would change something: an open gripper
        is not opened again, nor a reach started where it ends."""
        assert self._robot is not None
        robot = self._robot
        option = robot.option(name)
        if option.can_start().status is not OptionStatus.SUCCESS:
            return False
        if name == "gripper(open)":
            return not gripper_commanded_open(robot)
        if isinstance(option, ReachOption) and option.goal is not None:
            q = self.data.qpos[self.low.scene.arm_qpos]
            return float(np.max(np.abs(q - option.goal))) >= option.tolerance
        return True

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
        scores = vector[:n]
        if self.mask_unavailable and self._available.any():
            scores = np.where(self._available, scores, -np.inf)
        return int(np.argmax(scores)), vector[n:] * self.correction_scale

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
