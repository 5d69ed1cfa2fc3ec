"""The low-level block-assembly environment: impedance-reference actions at ``control_freq``."""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
import pinocchio as pin
from gymnasium import spaces

from hybrid_env.control import CartesianImpedanceController, ControlLoop, FilterFactors
from hybrid_env.display import NoDisplayError, require_display
from hybrid_env.envs.rewards import REWARD_TYPES, compute_reward, is_success, pose_errors
from hybrid_env.errors import HybridEnvError
from hybrid_env.perception import PerceivedPose, Perception
from hybrid_env.scene import HOME_Q, TABLE_TOP, Scene, SceneConfig, build_scene
from skills import spatial as quat

MAX_POSITION_STEP = 0.02
"""Largest change (m) of the reference position per env step (action component 1.0)."""

MAX_ROTATION_STEP = 0.1
"""Largest change (rad) of the reference orientation per env step (axis-angle norm 1.0)."""

MAX_REFERENCE_LEAD = 0.05
"""Farthest (m) the reference position may run ahead of the TCP (anti-windup)."""

WORKSPACE_LOW = np.array([-0.6, -0.9, TABLE_TOP + 0.015])
WORKSPACE_HIGH = np.array([0.7, 0.9, TABLE_TOP + 0.6])
"""Box (m, world) that bounds the reference position."""

DEFAULT_STIFFNESS = np.array([800.0, 800.0, 800.0, 60.0, 60.0, 60.0])
"""Cartesian stiffness of the fixed impedance mode: N/m (x, y, z), N·m/rad (rx, ry, rz)."""

STIFFNESS_LOW = np.array([100.0, 100.0, 100.0, 10.0, 10.0, 10.0])
STIFFNESS_HIGH = np.array([2000.0, 2000.0, 2000.0, 200.0, 200.0, 200.0])
DAMPING_RATIO_LOW, DAMPING_RATIO_HIGH = 0.5, 2.0
"""Bounds of the variable impedance mode (stiffness mapped log-uniformly, damping linearly)."""

REST_SPEED = 0.005
REST_SPIN = 0.05
"""A block is at rest below this speed (m/s) and angular speed (rad/s)."""

IMPEDANCE_MODES = ("fixed", "variable")
RENDER_MODES = ("human", "rgb_array", "depth_array")
_UNSTABLE_WARNINGS = np.array(
    [
        int(mujoco.mjtWarning.mjWARN_BADQACC),
        int(mujoco.mjtWarning.mjWARN_BADQPOS),
        int(mujoco.mjtWarning.mjWARN_BADQVEL),
    ]
)


class EnvSpecError(HybridEnvError, ValueError):
    """An invalid constructor argument of an env."""


class NoDisplayEnvError(EnvSpecError, NoDisplayError):
    """``render_mode='human'`` where no window can be opened (an :class:`EnvSpecError` as it
    always was, and a :class:`~hybrid_env.display.NoDisplayError`)."""


def _offset_range(
    name: str, value: float | tuple[tuple[float, float], tuple[float, float]]
) -> np.ndarray:
    """A (2, 2) array [[x_low, x_high], [y_low, y_high]] (m) from a number r (= ±r) or pairs."""
    arr = np.asarray(value, dtype=float)
    if arr.shape == ():
        if not np.isfinite(arr) or arr < 0:
            raise EnvSpecError(
                f"{name} must be a range >= 0 m or [[x_lo, x_hi], [y_lo, y_hi]], got {value!r}"
            )
        return np.array([[-arr, arr], [-arr, arr]], dtype=float)
    if arr.shape != (2, 2) or not np.all(np.isfinite(arr)) or np.any(arr[:, 0] > arr[:, 1]):
        raise EnvSpecError(
            f"{name} must be a range >= 0 m or [[x_lo, x_hi], [y_lo, y_hi]], got {value!r}"
        )
    return arr


class IiwaBlockAssemblyEnv(gym.Env[dict[str, np.ndarray], np.ndarray]):
    """KUKA LBR iiwa block assembly through a Cartesian impedance controller.

    ## Description
    A torque-controlled iiwa 14 R820 or iiwa 7 R800 with a three-finger block gripper picks a
    Voronoi block from a feeder and places it in its slot at the assembly site, where fixed
    cells of the patch leave room for exactly that block in exactly its pose. A Cartesian
    impedance controller runs at every 1 ms physics step; the agent moves its reference pose
    and commands the gripper at ``control_freq``.

    ## Action space
    ``Box(-1, 1, (7,), float32)``, or ``(19,)`` with ``impedance_mode="variable"``:

    | index | meaning | unit at 1.0 |
    | --- | --- | --- |
    | 0-2 | change of the reference TCP position, world x, y, z | 0.02 m |
    | 3-5 | change of the reference orientation, axis-angle in the world frame | 0.1 rad |
    | 6 | gripper: ≤ 0 lets the elastic band close it, > 0 opens it (linear in between) | — |
    | 7-12 | (variable) stiffness x..rz, log-uniform: [100, 2000] N/m, [10, 200] N·m/rad | — |
    | 13-18 | (variable) damping ratios, linear in [0.5, 2.0] | — |

    Out-of-range actions are clipped; NaN or infinite actions raise ``ValueError`` before they
    reach the simulator. The reference position stays within a workspace box over the table and
    at most 5 cm ahead of the TCP.

    ## Observation space
    ``Dict`` with ``observation`` (49,), ``achieved_goal`` (7,) and ``desired_goal`` (7,),
    float64. Poses are position (m, world) then quaternion (w, x, y, z).

    | slice | observation |
    | --- | --- |
    | 0-6 | joint positions (rad) |
    | 7-13 | joint velocities (rad/s) |
    | 14-16, 17-20 | TCP position, TCP quaternion |
    | 21-26 | TCP linear (m/s) and angular (rad/s) velocity, world frame |
    | 27 | gripper opening (m) |
    | 28-30, 31-34 | perceived block position and quaternion in the TCP frame |
    | 35-37, 38-41 | perceived block position and quaternion, world |
    | 42-44, 45-48 | perceived slot (target) position and quaternion, world |

    Block and slot enter the observation only through the perception model: with
    ``perception="position_only"`` their quaternions are the identity (unknown) and positions
    carry the episode's perception error. ``achieved_goal`` is the true block pose,
    ``desired_goal`` its true target pose (the GoalEnv convention, so HER can relabel).

    ## Rewards
    ``sparse``: 0 when the current block is placed (within 5 mm and 5° of its target, at rest,
    not touching the gripper), else −1. ``dense``: −(position error / 0.1 m) − (orientation
    error / π) + 1 on success. ``compute_reward(achieved_goal, desired_goal, info)`` reproduces
    the step reward; ``info`` holds ``reward_position``, ``reward_orientation``,
    ``reward_success``, ``position_error`` (m), ``orientation_error`` (rad),
    ``peak_contact_force`` (N, robot contacts during the step), ``controller_saturated``,
    ``is_success``, ``block_at_rest``, ``released``, ``sim_unstable``, ``blocks_placed``.

    ## Starting state
    The arm at its home configuration plus uniform noise of ±0.02 rad per joint, at rest, the
    gripper closed, the reference at the TCP pose; the feeder and the assembly site moved by
    offsets drawn from ``pick_offset`` and ``place_offset``; the blocks in the feeder queue.

    ## Episode end
    Terminated when every block is placed. Truncated when the simulation becomes unstable
    (``info["sim_unstable"] = True``, the last finite observation is returned) and by the
    ``TimeLimit`` wrapper (``max_episode_steps`` = 800 at 20 Hz, 40 s).

    ## Arguments
    ``robot`` ("iiwa14" | "iiwa7"), ``perception`` ("exact" | "position_only"),
    ``perception_noise`` (m, std), ``perception_bias`` (3, m), ``pick_offset`` and
    ``place_offset`` (a number r for ±r m in x and y, or [[x_lo, x_hi], [y_lo, y_hi]]),
    ``n_blocks``, ``block_seed``, ``reward_type`` ("sparse" | "dense"), ``control_freq`` (Hz;
    1 / control_freq must be a whole number of 1 ms physics steps), ``impedance_mode``
    ("fixed" | "variable"), ``stiffness`` (6, fixed mode), ``render_mode`` ("human",
    "rgb_array", "depth_array"), ``width``, ``height``, ``camera`` ("front" | "top").

    ## Version history
    * v0: initial version.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": list(RENDER_MODES), "render_fps": 20}

    def __init__(
        self,
        robot: str = "iiwa14",
        perception: str = "exact",
        perception_noise: float = 0.0,
        perception_bias: tuple[float, float, float] = (0.0, 0.0, 0.0),
        pick_offset: float | tuple[tuple[float, float], tuple[float, float]] = 0.0,
        place_offset: float | tuple[tuple[float, float], tuple[float, float]] = 0.0,
        n_blocks: int = 1,
        block_seed: int = 0,
        reward_type: str = "sparse",
        control_freq: float = 20.0,
        impedance_mode: str = "fixed",
        stiffness: tuple[float, ...] | np.ndarray = tuple(DEFAULT_STIFFNESS),
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera: str = "front",
    ) -> None:
        if reward_type not in REWARD_TYPES:
            raise EnvSpecError(
                f"unknown reward_type {reward_type!r}; accepted: {', '.join(REWARD_TYPES)}"
            )
        if impedance_mode not in IMPEDANCE_MODES:
            raise EnvSpecError(
                f"unknown impedance_mode {impedance_mode!r}; accepted: {', '.join(IMPEDANCE_MODES)}"
            )
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise EnvSpecError(
                f"unknown render_mode {render_mode!r}; accepted: None, {', '.join(RENDER_MODES)}"
            )
        if camera not in ("front", "top"):
            raise EnvSpecError(f"unknown camera {camera!r}; accepted: front, top")
        if not (
            isinstance(width, int)
            and isinstance(height, int)
            and 16 <= width <= 4096
            and 16 <= height <= 4096
        ):
            raise EnvSpecError(
                f"width and height must be integers in [16, 4096], got {width!r}, {height!r}"
            )
        self.scene: Scene = build_scene(
            SceneConfig(robot=robot, n_blocks=n_blocks, block_seed=block_seed)
        )
        self.model = self.scene.model
        self.data = mujoco.MjData(self.model)
        self._warnings = self.data.warning.number
        timestep = self.model.opt.timestep
        if not np.isfinite(control_freq) or control_freq <= 0:
            raise EnvSpecError(
                f"control_freq must be a positive number of Hz, got {control_freq!r}"
            )
        substeps = 1.0 / (control_freq * timestep)
        if abs(substeps - round(substeps)) > 1e-9 or round(substeps) < 1:
            raise EnvSpecError(
                f"the control period 1/{control_freq} s must be a whole number of {timestep} s "
                f"physics steps (e.g. control_freq 10, 20, 25, 50, 100)"
            )
        self.n_substeps = round(substeps)
        self.control_freq = float(control_freq)
        self.metadata = {**self.metadata, "render_fps": round(control_freq)}
        self.perception = Perception(perception, perception_noise, tuple(perception_bias))
        self.pick_offset = _offset_range("pick_offset", pick_offset)
        self.place_offset = _offset_range("place_offset", place_offset)
        self.reward_type = reward_type
        self.impedance_mode = impedance_mode
        self.stiffness = np.asarray(stiffness, dtype=float)
        # the nullspace target follows streamed joint paths (reach option), so it is filtered
        # as fast as the reference (10 ms) rather than the controller's cautious default
        self.controller = CartesianImpedanceController(
            self.scene.robot.model,
            self.scene.robot.tcp_frame,
            stiffness=self.stiffness,
            filters=FilterFactors(nullspace=0.1),
        )
        self.loop = ControlLoop(self.scene, self.controller)
        self._torque_limit = self.controller.torque_limit * (1.0 - 1e-9)
        self.render_mode = render_mode
        self.width, self.height, self.camera = width, height, camera
        self._renderer: mujoco.Renderer | None = None
        self._viewer: Any = None
        n_action = 7 if impedance_mode == "fixed" else 19
        self.action_space = spaces.Box(-1.0, 1.0, (n_action,), np.float32)
        self.observation_space = spaces.Dict(
            {
                "observation": spaces.Box(-np.inf, np.inf, (49,), np.float64),
                "achieved_goal": spaces.Box(-np.inf, np.inf, (7,), np.float64),
                "desired_goal": spaces.Box(-np.inf, np.inf, (7,), np.float64),
            }
        )
        self._home_feeder = self.scene.feeder_xy.copy()
        self._home_assembly = self.scene.assembly_xy.copy()
        self._robot_geom = np.zeros(self.model.ngeom, dtype=bool)
        self._robot_geom[self.scene.robot_geoms] = True
        self._block_dof = np.array(
            [self.model.jnt_dofadr[self.model.body_jntadr[b]] for b in self.scene.block_bodies]
        )
        self._ref_pos = np.zeros(3)
        self._ref_quat = np.array([1.0, 0.0, 0.0, 0.0])
        self._current = 0
        self._peak_force = 0.0
        self._saturated = False
        self._unstable = False
        self._last_obs: dict[str, np.ndarray] | None = None
        self._block_error = np.zeros(3)
        self._slot_error = np.zeros(3)

    @property
    def reference_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The impedance reference the actions move: position (m) and quaternion (w, x, y, z)."""
        return self._ref_pos.copy(), self._ref_quat.copy()

    def perceive(self, target: str) -> PerceivedPose:
        """What the perception model reports now of the current ``"block"`` or its ``"slot"``.

        Raises:
            EnvSpecError: another target name.
        """
        if target == "block":
            position, quat = self._block_pose(self._current)
            return self.perception.observe(position, quat, self._block_error)
        if target == "slot":
            position, quat = self.scene.target_pose(self._current)
            return self.perception.observe(position, quat, self._slot_error)
        raise EnvSpecError(f"unknown perception target {target!r}; accepted: block, slot")

    def observation(self) -> dict[str, np.ndarray]:
        """The observation of the current state (see the class documentation)."""
        return self._observation()

    def step_info(self, obs: dict[str, np.ndarray]) -> dict[str, Any]:
        """The ``info`` dict that :meth:`step` would return for ``obs`` now."""
        return self._info(obs)

    @property
    def current_block(self) -> int:
        """Index of the block the episode is placing now."""
        return self._current

    def block_placed(self, k: int) -> bool:
        """Whether block ``k`` is in its slot now: within 5 mm and 5° of its target pose,
        released (not touching the gripper) and at rest (see :meth:`_at_rest`)."""
        body = self.scene.block_bodies[k]
        achieved = np.concatenate([self.data.xpos[body], self.data.xquat[body]])
        desired = np.concatenate(self.scene.target_pose(k))
        facts = {"released": not self.touching_gripper(k), "block_at_rest": self._at_rest(k)}
        return bool(is_success(achieved, desired, facts))

    def advance_block(self) -> bool:
        """Move on to the next block when the current one is placed (see :meth:`block_placed`)
        and another remains; returns whether it moved on. Skills that drive the physics with
        :meth:`physics_step` call this between blocks; :meth:`step` does it itself."""
        if self._current >= self.scene.n_blocks - 1 or not self.block_placed(self._current):
            return False
        self._current += 1
        return True

    # ------------------------------------------------------------------ lifecycle hooks
    def initialize_episode(self) -> None:
        """Draw the layout offsets and the start configuration; put everything at rest."""
        rng = self.np_random
        feeder = self._home_feeder + rng.uniform(self.pick_offset[:, 0], self.pick_offset[:, 1])
        assembly = self._home_assembly + rng.uniform(
            self.place_offset[:, 0], self.place_offset[:, 1]
        )
        self.scene.move_layout(feeder, assembly)
        q0 = HOME_Q + rng.uniform(-0.02, 0.02, 7)
        self.scene.reset(self.data, q0)
        self._block_error = self.perception.draw_error(rng)
        self._slot_error = self.perception.draw_error(rng)
        self.controller.set_stiffness(self.stiffness)
        self.controller.set_damping_ratio(1.0)
        q, qd = self.loop.state(self.data)
        robot = self.scene.robot
        # every episode starts the torque-rate limit from the holding torque, as after power-up
        self.controller.reset(q, qd, tau=pin.nonLinearEffects(robot.model, robot.data, q, qd))
        self._ref_pos = self.data.site_xpos[self.scene.tcp_site].copy()
        mujoco.mju_mat2Quat(self._ref_quat, self.data.site_xmat[self.scene.tcp_site])
        self._current = 0
        self._unstable = False
        self._peak_force = 0.0

    def before_substep(self) -> None:
        """Compute the impedance controller's torques for this 1 ms step."""
        tau = self.loop.apply(self.data)
        if not self._saturated and np.any(np.abs(tau) >= self._torque_limit):
            self._saturated = True

    def after_substep(self) -> None:
        """Track the peak robot contact force and detect simulator instability."""
        data = self.data
        if self._warnings[_UNSTABLE_WARNINGS].any():
            self._unstable = True
        ncon = data.ncon
        if ncon:
            geoms = data.contact.geom[:ncon]
            robot = self._robot_geom[geoms[:, 0]] | self._robot_geom[geoms[:, 1]]
            if robot.any():
                normal = data.efc_force[data.contact.efc_address[:ncon][robot]]
                self._peak_force = max(self._peak_force, float(np.max(np.abs(normal))))

    def after_step(self) -> None:
        """Check the simulation state for non-finite values."""
        if not (np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel))):
            self._unstable = True

    def physics_step(self) -> None:
        """One 1 ms physics step with its hooks: controller torques, ``mj_step``, bookkeeping.

        Skills that drive the controller's reference at 1 kHz (the reach and fine options) call
        this instead of :meth:`step`.
        """
        self.before_substep()
        mujoco.mj_step(self.model, self.data)
        self.after_substep()

    @property
    def peak_contact_force(self) -> float:
        """Largest robot contact normal force (N) since the last :meth:`step` (or, for skills
        that only call :meth:`physics_step`, since the episode started)."""
        return self._peak_force

    @property
    def sim_unstable(self) -> bool:
        """Whether the simulation became unstable since the episode started."""
        return self._unstable

    # ------------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode (see the class docstring, "Starting state")."""
        super().reset(seed=seed)
        self.initialize_episode()
        obs = self._observation()
        self._last_obs = obs
        info = self._info(obs, reward_terms=(0.0, 0.0, 0.0))
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Apply one action for ``1 / control_freq`` s of simulated time."""
        self._apply_action(action)
        self._peak_force = 0.0
        self._saturated = False
        for _ in range(self.n_substeps):
            self.physics_step()
            if self._unstable:
                break
        self.after_step()
        if self._unstable:
            assert self._last_obs is not None
            info = self._info(self._last_obs, reward_terms=(0.0, 0.0, 0.0))
            info["sim_unstable"] = True
            reward = float(
                self.compute_reward(
                    self._last_obs["achieved_goal"], self._last_obs["desired_goal"], info
                )
            )
            return self._last_obs, reward, False, True, info
        obs = self._observation()
        info = self._info(obs)
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        if info["is_success"] and self._current < self.scene.n_blocks - 1:
            self._current += 1
            info["blocks_placed"] = self._current
            obs = self._observation()
        self._last_obs = obs
        terminated = bool(info["blocks_placed"] == self.scene.n_blocks)
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, False, info

    def compute_reward(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any
    ) -> np.ndarray | float:
        """Reward of ``achieved_goal`` for ``desired_goal`` (vectorised; see the docstring)."""
        return compute_reward(achieved_goal, desired_goal, info, self.reward_type)

    def compute_terminated(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any
    ) -> np.ndarray | bool:
        """Whether the transition ends the episode: the last block is placed."""
        success = is_success(achieved_goal, desired_goal, info)
        return success & (self._current == self.scene.n_blocks - 1)

    def compute_truncated(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any
    ) -> np.ndarray | bool:
        """Whether the transition is cut short: an unstable simulation (time limits aside)."""
        if isinstance(info, dict):
            return bool(info.get("sim_unstable", False))
        return np.array([bool(item.get("sim_unstable", False)) for item in info])

    def render(self) -> np.ndarray | None:
        """Render according to ``render_mode`` (RGB uint8 (H, W, 3), depth float32 (H, W) m)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode to make().")
            return None
        if self.render_mode == "human":
            return self._render_human()
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, height=self.height, width=self.width)
        if self.render_mode == "depth_array":
            self._renderer.enable_depth_rendering()
        self._renderer.update_scene(self.data, camera=self.camera)
        return self._renderer.render()

    def close(self) -> None:
        """Release the renderer and the viewer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    # ------------------------------------------------------------------ internals
    def _render_human(self) -> None:
        if self._viewer is None:
            require_display(
                "render_mode='human'",
                "use render_mode='rgb_array' headless",
                error=NoDisplayEnvError,
            )
            import mujoco.viewer

            self._viewer = mujoco.viewer.launch_passive(self.model, self.data)
        self._viewer.sync()
        return None

    def _apply_action(self, action: np.ndarray) -> None:
        action = np.asarray(action, dtype=float)
        if action.shape != self.action_space.shape:
            raise ValueError(
                f"action must have shape {self.action_space.shape}, got {action.shape}"
            )
        if not np.all(np.isfinite(action)):
            raise ValueError(
                f"action contains NaN or infinite values: {action}; actions must be finite"
            )
        action = np.clip(action, -1.0, 1.0)
        tcp = self.data.site_xpos[self.scene.tcp_site]
        target = np.clip(
            self._ref_pos + MAX_POSITION_STEP * action[:3], WORKSPACE_LOW, WORKSPACE_HIGH
        )
        lead = target - tcp
        distance = float(np.linalg.norm(lead))
        if distance > MAX_REFERENCE_LEAD:
            target = tcp + lead * (MAX_REFERENCE_LEAD / distance)
        self._ref_pos = target
        rotation = MAX_ROTATION_STEP * action[3:6]
        angle = float(np.linalg.norm(rotation))
        if angle > 1e-12:
            delta = np.empty(4)
            mujoco.mju_axisAngle2Quat(delta, rotation / angle, angle)
            self._ref_quat = quat.multiply(delta, self._ref_quat)
            self._ref_quat /= np.linalg.norm(self._ref_quat)
        self.controller.set_reference(self._ref_pos, self._ref_quat)
        self.data.ctrl[self.scene.gripper_actuator] = float(np.clip(action[6], 0.0, 1.0))
        if self.impedance_mode == "variable":
            unit = (action[7:13] + 1.0) / 2.0
            stiffness = STIFFNESS_LOW * (STIFFNESS_HIGH / STIFFNESS_LOW) ** unit
            damping = (
                DAMPING_RATIO_LOW
                + (DAMPING_RATIO_HIGH - DAMPING_RATIO_LOW) * (action[13:19] + 1.0) / 2.0
            )
            self.controller.set_stiffness(stiffness)
            self.controller.set_damping_ratio(damping)

    def _block_pose(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        body = self.scene.block_bodies[k]
        return self.data.xpos[body].copy(), self.data.xquat[body].copy()

    def _observation(self) -> dict[str, np.ndarray]:
        scene, data = self.scene, self.data
        tcp_pos = data.site_xpos[scene.tcp_site].copy()
        tcp_quat = np.empty(4)
        mujoco.mju_mat2Quat(tcp_quat, data.site_xmat[scene.tcp_site])
        tcp_vel = np.empty(6)
        mujoco.mj_objectVelocity(
            self.model, data, mujoco.mjtObj.mjOBJ_SITE, scene.tcp_site, tcp_vel, 0
        )
        block_pos, block_quat = self._block_pose(self._current)
        slot_pos, slot_quat = scene.target_pose(self._current)
        seen_block = self.perception.observe(block_pos, block_quat, self._block_error)
        seen_slot = self.perception.observe(slot_pos, slot_quat, self._slot_error)
        inverse = quat.conjugate(tcp_quat)
        block_in_tcp = quat.rotate(inverse, seen_block.position - tcp_pos)
        quat_in_tcp = quat.multiply(inverse, seen_block.quat)
        observation = np.concatenate(
            [
                data.qpos[scene.arm_qpos],
                data.qvel[scene.arm_dof],
                tcp_pos,
                tcp_quat,
                tcp_vel[3:],
                tcp_vel[:3],
                [data.qpos[scene.finger_qpos]],
                block_in_tcp,
                quat_in_tcp,
                seen_block.position,
                seen_block.quat,
                seen_slot.position,
                seen_slot.quat,
            ]
        )
        return {
            "observation": observation,
            "achieved_goal": np.concatenate([block_pos, block_quat]),
            "desired_goal": np.concatenate([slot_pos, slot_quat]),
        }

    def touching_gripper(self, k: int) -> bool:
        """Whether block ``k`` touches any robot or gripper geom."""
        data = self.data
        ncon = data.ncon
        if not ncon:
            return False
        geoms = data.contact.geom[:ncon]
        block = self.scene.block_geoms[k]
        with_block = (geoms[:, 0] == block) | (geoms[:, 1] == block)
        other = np.where(geoms[:, 0] == block, geoms[:, 1], geoms[:, 0])
        return bool(np.any(with_block & self._robot_geom[other]))

    def _at_rest(self, k: int) -> bool:
        """Whether block ``k`` moves slower than ``REST_SPEED`` (m/s) and ``REST_SPIN`` (rad/s)."""
        dof = self._block_dof[k]
        velocity = self.data.qvel[dof : dof + 6]
        return bool(
            np.linalg.norm(velocity[:3]) < REST_SPEED and np.linalg.norm(velocity[3:]) < REST_SPIN
        )

    def _info(
        self, obs: dict[str, np.ndarray], reward_terms: tuple[float, float, float] | None = None
    ) -> dict[str, Any]:
        k = self._current
        at_rest = self._at_rest(k)
        released = not self.touching_gripper(k)
        position_error, orientation_error = pose_errors(obs["achieved_goal"], obs["desired_goal"])
        flags = {"block_at_rest": at_rest, "released": released}
        success = bool(is_success(obs["achieved_goal"], obs["desired_goal"], flags))
        if reward_terms is None:
            if self.reward_type == "sparse":
                reward_terms = (0.0, 0.0, float(success) - 1.0)
            else:
                reward_terms = (
                    -float(position_error) / 0.1,
                    -float(orientation_error) / np.pi,
                    float(success),
                )
        return {
            "reward_position": reward_terms[0],
            "reward_orientation": reward_terms[1],
            "reward_success": reward_terms[2],
            "position_error": float(position_error),
            "orientation_error": float(orientation_error),
            "peak_contact_force": self._peak_force,
            "controller_saturated": self._saturated,
            "is_success": success,
            "block_at_rest": at_rest,
            "released": released,
            "sim_unstable": False,
            "blocks_placed": k + int(success),
        }
