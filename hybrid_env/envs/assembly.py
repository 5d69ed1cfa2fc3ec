"""The low-level block-assembly environment: impedance-reference actions at ``control_freq``."""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np

from hybrid_env.control.guard import GuardLimits
from hybrid_env.envs.actions import ENV_START_STIFFNESS, action_space
from hybrid_env.envs.arguments import (
    RENDER_MODES,
    check_choices,
    check_observation_mode,
    check_robot_model,
    control_substeps,
    draw_layout,
    offset_range,
    yaw_range,
)
from hybrid_env.envs.control_stack import control_stack
from hybrid_env.envs.copies import FaithfulCopies, record_arguments
from hybrid_env.envs.episode import EpisodeGuard
from hybrid_env.envs.images import IMAGE_SIZE
from hybrid_env.envs.info import info_flag, step_info
from hybrid_env.envs.monitor import LimitAudit, SimulationMonitor
from hybrid_env.envs.observation import Observer, observation_space
from hybrid_env.envs.reference import GuardedReferenceInput
from hybrid_env.envs.rendering import EnvRenderer
from hybrid_env.envs.rewards import compute_reward, is_success
from hybrid_env.envs.stream import StreamRunner
from hybrid_env.envs.substeps import SubstepRunner
from hybrid_env.perception import PerceivedPose, Perception
from hybrid_env.robot_model import RobotModel, power_up, sensor_seed
from hybrid_env.scene import HOME_Q, Scene, SceneConfig, build_scene
from hybrid_env.scene.person import PersonObstacle

START_Q_NOISE = 0.02
"""Half-width (rad) of the uniform noise added to each joint of :data:`HOME_Q` at a reset."""


class IiwaBlockAssemblyEnv(
    GuardedReferenceInput, FaithfulCopies, gym.Env[dict[str, np.ndarray], np.ndarray]
):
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
    reach the simulator. The reference goes through the env's reference guard (``guard``, as
    every skill's :meth:`set_reference`) once the action moved it within a box over the table:
    at most 5 cm and 0.5 rad ahead of the TCP, 150 N and 30 N·m of stiffness wrench per axis.

    ## Observation space
    ``Dict`` with ``observation`` (49,), ``achieved_goal`` (7,) and ``desired_goal`` (7,),
    float64; poses are position (m, world) then quaternion (w, x, y, z). With
    ``observation_mode="rgbd"`` also ``rgbd``, the overhead camera's colour and depth image
    (uint8, (``image_size``, 4), :mod:`hybrid_env.envs.images`).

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
    ``reward_success``, ``position_error`` (m), ``orientation_error`` (rad), ``peak_force_<c>``
    (N, the step's peak robot contact force on c: environment, block, person, self), ``is_success``,
    ``controller_saturated``, ``block_at_rest``, ``released``, ``sim_unstable``, ``blocks_placed``,
    ``safety_stop`` (None, or why the safety controller stopped the robot).

    ## Starting state
    The arm at its home configuration plus uniform noise of ±0.02 rad per joint, at rest, the
    gripper closed, the reference at the TCP pose; the feeder and the assembly site moved by
    offsets drawn from ``pick_offset`` and ``place_offset`` and turned by yaws drawn from
    ``pick_yaw`` and ``place_yaw`` (:func:`draw_layout`); the blocks in the feeder queue.

    ## Episode end
    Terminated when every block is placed or the safety controller (:mod:`hybrid_env.safety`)
    stops the robot (``info["safety_stop"]`` the reason). Truncated when the simulation becomes
    unstable (``info["sim_unstable"] = True``, the last finite observation is returned) and by
    the ``TimeLimit`` wrapper (``max_episode_steps`` = 800 at 20 Hz, 40 s). A step before the
    first reset or after the episode ended raises ``gymnasium.error.ResetNeeded``.

    ## Rendering and copies
    ``rgb_array``, ``depth_array``, ``human`` (the viewer): :mod:`hybrid_env.envs.rendering`.
    ``deepcopy``, ``copy``, pickle step exactly as the original: :mod:`hybrid_env.envs.copies`.

    ## Arguments
    ``robot`` ("iiwa14" | "iiwa7"), ``robot_model`` ("ideal" | "realistic" | a ``RobotModel``:
    friction, sensor noise, latency and payload the controller does not know, see
    :mod:`hybrid_env.robot_model`), ``perception`` ("exact" | "position_only" | "camera" |
    "camera_pose", see :mod:`hybrid_env.perception`), ``perception_noise`` (m, std),
    ``perception_bias`` (3, m), ``camera_mount_error`` (6: m, rad), ``camera_calibration`` (a
    file of ``scripts.calibrate_camera``: the estimator's camera pose), ``pick_offset`` and
    ``place_offset`` (r for ±r m in x and y, or [[x_lo, x_hi], [y_lo, y_hi]]), ``pick_yaw``
    and ``place_yaw`` (rad about world z, added to the feeder's and the patch's: r for ±r, or
    [low, high]; within ±π),
    ``n_blocks``, ``block_seed``, ``reward_type`` ("sparse" | "dense"), ``control_freq`` (Hz;
    1 / control_freq must be a whole number of 1 ms physics steps), ``impedance_mode``
    ("fixed" | "variable"), ``stiffness`` (6, fixed mode), ``render_mode`` ("human",
    "rgb_array", "depth_array"), ``width``, ``height``, ``camera`` ("front" | "top"), ``safety``
    ("default" | "collaborative" | "off" | the path of a safety configuration YAML),
    ``reference_guard`` (a :class:`~hybrid_env.control.guard.GuardLimits` or its fields),
    ``obstacle`` (a :class:`~hybrid_env.scene.person.PersonObstacle` in the cell, or None),
    ``observation_mode`` ("state" | "rgbd"), ``image_size`` ((height, width) pixels),
    ``controller_implementation`` ("compiled", default | "numpy", :mod:`hybrid_env.control`).

    ## Version history
    * v0: initial version; ``robot_model``, ``observation_mode``, ``image_size``, ``pick_yaw``,
      ``place_yaw``, ``controller_implementation`` added in v0.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": list(RENDER_MODES), "render_fps": 20}

    @record_arguments
    def __init__(
        self,
        robot: str = "iiwa14",
        perception: str = "exact",
        perception_noise: float = 0.0,
        perception_bias: tuple[float, float, float] = (0.0, 0.0, 0.0),
        camera_mount_error: tuple[float, ...] = (0.0,) * 6,
        camera_calibration: str | None = None,
        pick_offset: float | tuple[tuple[float, float], tuple[float, float]] = 0.0,
        place_offset: float | tuple[tuple[float, float], tuple[float, float]] = 0.0,
        pick_yaw: float | tuple[float, float] = 0.0,
        place_yaw: float | tuple[float, float] = 0.0,
        n_blocks: int = 1,
        block_seed: int = 0,
        reward_type: str = "sparse",
        control_freq: float = 20.0,
        impedance_mode: str = "fixed",
        stiffness: tuple[float, ...] | np.ndarray = tuple(ENV_START_STIFFNESS),
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera: str = "front",
        safety: str = "default",
        reference_guard: GuardLimits | dict[str, Any] | None = None,
        robot_model: str | RobotModel = "ideal",
        obstacle: PersonObstacle | None = None,
        observation_mode: str = "state",
        image_size: tuple[int, int] = IMAGE_SIZE,
        controller_implementation: str = "compiled",
    ) -> None:
        check_choices(reward_type, impedance_mode, render_mode, camera, width, height)
        self.robot_model = check_robot_model(robot_model)
        options = {"robot_model": self.robot_model, "obstacle": obstacle}
        self.scene: Scene = build_scene(SceneConfig(robot, n_blocks, block_seed, **options))
        self.model = self.scene.model
        self.data = mujoco.MjData(self.model)
        self.n_substeps = control_substeps(control_freq, self.model.opt.timestep)
        self.control_freq = float(control_freq)
        self.metadata = {**self.metadata, "render_fps": round(control_freq)}
        self.perception = Perception(perception, perception_noise, tuple(perception_bias))
        self.pick_offset = offset_range("pick_offset", pick_offset)
        self.place_offset = offset_range("place_offset", place_offset)
        self.pick_yaw = yaw_range("pick_yaw", pick_yaw)
        self.place_yaw = yaw_range("place_yaw", place_yaw)
        self.reward_type, self.impedance_mode = reward_type, impedance_mode
        self.stiffness = np.asarray(stiffness, dtype=float)
        choices = (reference_guard, self.robot_model, safety, controller_implementation)
        stack = control_stack(self.scene, self.stiffness, *choices)
        self.guard, self.controller, self.loop, self.safety = stack
        self._monitor = SimulationMonitor(self.scene, self.data, self.controller.torque_limit)
        images = check_observation_mode(observation_mode, image_size)
        self._observer = Observer(
            self.scene, self.data, self.perception, camera_mount_error, camera_calibration, images
        )
        parts = (self.loop, self.controller, self.safety, self._monitor, self._observer)
        self._substeps = SubstepRunner(self.model, self.data, *parts, (self, IiwaBlockAssemblyEnv))
        self._stream = StreamRunner(self._substeps, self.controller, self.scene, self.data)
        self.render_mode = render_mode
        self.width, self.height, self.camera = width, height, camera
        self.renderer = EnvRenderer(self.model, self.data, self.metadata["render_fps"])
        self.action_space = action_space(impedance_mode)
        self.observation_space = observation_space(self._observer.images)
        self._home = (self.scene.feeder_xy.copy(), self.scene.assembly_xy.copy())
        self._ref_pos, self._ref_quat = np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
        self._current = 0
        self._last_obs: dict[str, np.ndarray] | None = None
        self._episode = EpisodeGuard()

    @property
    def reference_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The impedance reference the actions move: position (m) and quaternion (w, x, y, z)."""
        return self._ref_pos.copy(), self._ref_quat.copy()

    def perceive(self, target: str) -> PerceivedPose:
        """What the perception model reports now of the current ``"block"`` or its ``"slot"``.

        Raises:
            EnvSpecError: another target name.
        """
        return self._observer.perceive(target, self._current)

    def observation(self) -> dict[str, np.ndarray]:
        """The observation of the current state (see the class documentation)."""
        return self._observer.observe(self._current)

    def step_info(
        self, obs: dict[str, np.ndarray], terms: tuple[float, float, float] | None = None
    ) -> dict[str, Any]:
        """The ``info`` dict that :meth:`step` would return for ``obs`` now (with the reward
        ``terms`` instead of those of ``reward_type`` if given; a reset reports zeros)."""
        reason = self.safety.reason
        return step_info(self._monitor, self._current, obs, self.reward_type, terms, reason)

    @property
    def current_block(self) -> int:
        """Index of the block the episode is placing now."""
        return self._current

    def block_placed(self, k: int) -> bool:
        """Whether block ``k`` is in its slot now (:meth:`SimulationMonitor.placed`)."""
        return self._monitor.placed(k)

    def touching_gripper(self, k: int) -> bool:
        """Whether block ``k`` touches any robot or gripper geom."""
        return self._monitor.touching_gripper(k)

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
        """Draw the layout (:func:`draw_layout`) and the start configuration; all at rest."""
        rng = self.np_random
        offsets, yaws = (self.pick_offset, self.place_offset), (self.pick_yaw, self.place_yaw)
        draw_layout(self.scene, rng, self._home, offsets, yaws)
        q0 = HOME_Q + rng.uniform(-START_Q_NOISE, START_Q_NOISE, 7)
        self.scene.reset(self.data, q0)
        self._observer.draw_errors(rng)
        self.controller.set_stiffness(self.stiffness)
        self.controller.set_damping_ratio(1.0)
        power_up(self.loop, self.controller, self.data, sensor_seed(self.robot_model, rng))
        self._ref_pos = self.data.site_xpos[self.scene.tcp_site].copy()
        mujoco.mju_mat2Quat(self._ref_quat, self.data.site_xmat[self.scene.tcp_site])
        self._current = 0
        self.guard.reset()
        self._monitor.start_episode()
        self.safety.reset(self.data)

    def before_substep(self) -> None:
        """The impedance controller's torques for this 1 ms step, or the safety's braking."""
        self._monitor.check_torque(self.safety.command(self.data, self.loop.apply(self.data)))

    def after_substep(self) -> None:
        """Safety monitoring, the simulation monitor's bookkeeping, a closing of the gripper."""
        self.safety.observe(self.data)
        self._monitor.after_substep()
        self._observer.after_substep()

    def after_step(self) -> None:
        """Check the simulation state for non-finite values."""
        self._monitor.after_step()

    def physics_step(self) -> None:
        """One 1 ms physics step with its hooks: controller and safety torques, ``mj_step``,
        bookkeeping; in the compiled loop where that is exact (:class:`SubstepRunner`). Skills
        that drive the reference at 1 kHz call this instead of :meth:`step`."""
        self._substeps.step()

    @property
    def peak_forces(self) -> dict[str, float]:
        """Largest robot contact normal force (N) per category since the episode started,
        keyed ``peak_force_<category>`` (:mod:`hybrid_env.scene.contacts`)."""
        return self._monitor.episode_forces()

    @property
    def limit_audit(self) -> LimitAudit:
        """The episode so far against the safety limits: joint speeds, robot–environment force."""
        return self._monitor.audit()

    @property
    def sim_unstable(self) -> bool:
        """Whether the simulation became unstable since the episode started."""
        return self._monitor.unstable

    # ------------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode (see the class docstring, "Starting state")."""
        super().reset(seed=seed)
        self.initialize_episode()
        obs = self._last_obs = self.observation()
        info = self.step_info(obs, (0.0, 0.0, 0.0))
        self._episode.start()
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Apply one action for ``1 / control_freq`` s of simulated time.

        Raises:
            ResetNeeded: before the first reset or after the episode ended.
        """
        self._episode.check_step()
        self._apply_action(action)
        self._monitor.start_step()
        self._substeps.run(self.n_substeps, self.physics_step)
        self.after_step()
        if self._monitor.unstable:
            assert self._last_obs is not None
            obs, info = self._last_obs, self.step_info(self._last_obs, (0.0, 0.0, 0.0))
            info["sim_unstable"] = True
            reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
            self._episode.finish(False, True)
            return obs, reward, False, True, info
        obs = self.observation()
        info = self.step_info(obs)
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        if info["is_success"] and self._current < self.scene.n_blocks - 1:
            self._current += 1
            info["blocks_placed"] = self._current
            obs = self.observation()
        self._last_obs = obs
        terminated = bool(info["blocks_placed"] == self.scene.n_blocks or info["safety_stop"])
        truncated = False
        if self.render_mode == "human":
            self.render()
            truncated = info["window_closed"] = self.renderer.closed_by_user()
        self._episode.finish(terminated, truncated)
        return obs, reward, terminated, truncated, info

    def compute_reward(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any
    ) -> np.ndarray | float:
        """Reward of ``achieved_goal`` for ``desired_goal`` (vectorised; see the docstring)."""
        return compute_reward(achieved_goal, desired_goal, info, self.reward_type)

    def compute_terminated(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any
    ) -> np.ndarray | bool:
        """Whether the transition ends the episode: the last block placed, or a safety stop
        (``info``: one step's info dict, a scalar answer, or a sequence of them, one per row)."""
        success = is_success(achieved_goal, desired_goal, info)
        last = self._current == self.scene.n_blocks - 1
        return (success & last) | info_flag(info, "safety_stop")

    def compute_truncated(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any
    ) -> np.ndarray | bool:
        """Whether the transition is cut short: an unstable simulation (time limits aside)."""
        return info_flag(info, "sim_unstable")

    def render(self) -> np.ndarray | None:
        """Render according to ``render_mode`` (RGB uint8 (H, W, 3), depth float32 (H, W) m)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode to make().")
            return None
        return self.renderer.render(self.render_mode, self.width, self.height, self.camera)

    def close(self) -> None:
        """Release the renderers and the viewer."""
        self.renderer.close()
        self._observer.close()
