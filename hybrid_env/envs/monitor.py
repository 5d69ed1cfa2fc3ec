"""What the low-level env measures of the simulator's truth, besides the observation.

Per physics step: the peak normal force of robot contacts by what the robot touches
(:mod:`hybrid_env.scene.contacts`: environment, block, person, self), kept per env step and per
episode; the episode's audit against the safety limits (:class:`LimitAudit`: the largest joint
speed ÷ its limit, the longest stretch of robot–environment force above
:data:`ENVIRONMENT_FORCE_LIMIT`); whether a commanded torque reached its limit, and whether the
simulation became
unstable (MuJoCo's bad-qacc/qpos/qvel warnings, non-finite state). Per placed block: whether it
touches a robot or gripper geom, whether it is at rest (slower than :data:`REST_SPEED` and
:data:`REST_SPIN`) and whether it is placed (:func:`hybrid_env.envs.rewards.is_success` with
those two facts). None of it is known to the robot: it serves rewards, success measurement
and the ``info`` dict. The per-physics-step work runs in two small numba kernels
(:mod:`hybrid_env.envs.monitor_kernel`).

Units: N, N·m, m/s, rad/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from hybrid_env.envs.monitor_kernel import monitor_kernels
from hybrid_env.envs.rewards import is_success
from hybrid_env.scene import Scene
from hybrid_env.scene.contacts import CONTACT_CATEGORIES, ContactCategories, named_forces

REST_SPEED = 0.005
REST_SPIN = 0.05
"""A block is at rest below this speed (m/s) and angular speed (rad/s)."""

ENVIRONMENT_FORCE_LIMIT = 150.0
"""Robot–environment contact force (N) that only an impact transient may exceed (issue 16:
for at most :data:`IMPACT_TRANSIENT`)."""
IMPACT_TRANSIENT = 0.010
"""The longest stretch (s) the robot–environment force may stay above
:data:`ENVIRONMENT_FORCE_LIMIT`."""

SATURATION_TOLERANCE = 1e-9
"""Relative margin below the torque limit at which a commanded torque counts as saturated."""

_BAD_STATE = np.array(
    [
        int(mujoco.mjtWarning.mjWARN_BADQACC),
        int(mujoco.mjtWarning.mjWARN_BADQPOS),
        int(mujoco.mjtWarning.mjWARN_BADQVEL),
    ]
)


@dataclass(frozen=True)
class LimitAudit:
    """An episode measured against the safety limits, from the simulator's truth.

    Attributes:
        peak_speed_ratio: the largest |q̇| / speed limit over the arm joints and physics steps
            (1: at the datasheet limit).
        speed_joint: the joint (1–7) it was on.
        environment_over_limit: the longest stretch (s) of physics steps whose largest
            robot–environment contact force exceeded :data:`ENVIRONMENT_FORCE_LIMIT`.
    """

    peak_speed_ratio: float
    speed_joint: int
    environment_over_limit: float


class SimulationMonitor:
    """Reads the facts above from an env's data.

    Args:
        scene: the work cell.
        data: the env's simulation state.
        torque_limit: the controller's torque saturation per joint (N·m).

    Attributes:
        step_peaks: largest robot contact normal force (N) per contact category
            (:data:`~hybrid_env.scene.contacts.CONTACT_CATEGORIES` order) since
            :meth:`start_step` (or :meth:`start_episode`).
        episode_peaks: the same since :meth:`start_episode`.
        speed_ratio: the largest |q̇| / speed limit per arm joint since :meth:`start_episode`.
        saturated: whether a torque reached the limit since :meth:`start_step`.
        unstable: whether the simulation became unstable since :meth:`start_episode`.
    """

    def __init__(self, scene: Scene, data: mujoco.MjData, torque_limit: np.ndarray) -> None:
        model = scene.model
        self._scene = scene
        self._data = data
        self._warnings = data.warning.number
        self._torque_limit = np.ascontiguousarray(torque_limit * (1.0 - SATURATION_TOLERANCE))
        categories = ContactCategories(scene)
        self._robot, self._category = categories.robot, categories.category
        self._robot_geoms = frozenset(np.flatnonzero(self._robot).tolist())
        self._substep_facts, self._torque_reached = monitor_kernels()
        self._block_dof = np.array(
            [model.jnt_dofadr[model.body_jntadr[b]] for b in scene.block_bodies]
        )
        self.step_peaks = np.zeros(len(CONTACT_CATEGORIES))
        self.episode_peaks = np.zeros(len(CONTACT_CATEGORIES))
        self._dof = np.ascontiguousarray(scene.arm_dof, dtype=np.int64)
        self._speed_limit = np.ascontiguousarray(scene.robot.limits.velocity, dtype=float)
        self.speed_ratio = np.zeros(len(self._dof))
        self._stretch = np.array(
            [float(model.opt.timestep), ENVIRONMENT_FORCE_LIMIT, 0.0, 0.0], dtype=float
        )
        self.saturated = False
        self.unstable = False

    @property
    def kernel_arguments(self) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
        """For a kernel that does :meth:`check_torque` and :meth:`after_substep` itself: the
        warning counters and (the bad-state warning indices, robot-geom flags, contact
        categories, :attr:`step_peaks`, :attr:`episode_peaks`, the saturation limits (N·m), the
        arm's dof addresses, speed limits (rad/s), :attr:`speed_ratio` and the force-stretch
        state of :func:`~hybrid_env.envs.monitor_kernel.substep_facts`), the monitor's own
        arrays; it sets :attr:`saturated` and :attr:`unstable` after."""
        arrays = (_BAD_STATE, self._robot, self._category, self.step_peaks, self.episode_peaks)
        audit = (self._dof, self._speed_limit, self.speed_ratio, self._stretch)
        return self._warnings, (*arrays, self._torque_limit, *audit)

    def start_episode(self) -> None:
        """Forget the instability, the peak forces and the audit of the last episode."""
        self.unstable = False
        self.step_peaks[:] = 0.0
        self.episode_peaks[:] = 0.0
        self.speed_ratio[:] = 0.0
        self._stretch[2:] = 0.0

    def start_step(self) -> None:
        """Forget the peak forces and the saturation of the last env step."""
        self.step_peaks[:] = 0.0
        self.saturated = False

    def check_torque(self, tau: np.ndarray) -> None:
        """Note whether the commanded joint torques ``tau`` (N·m) reach the torque limit."""
        if not self.saturated and self._torque_reached(tau, self._torque_limit):
            self.saturated = True

    def after_substep(self) -> None:
        """Track the peak robot contact forces per category, audit joint speeds and the
        robot–environment force, and detect simulator instability (one call of
        :func:`~hybrid_env.envs.monitor_kernel.substep_facts`)."""
        data = self._data
        contact = data.contact
        if self._substep_facts(
            self._warnings,
            _BAD_STATE,
            contact.geom,
            contact.efc_address,
            data.efc_force,
            self._robot,
            self._category,
            self.step_peaks,
            self.episode_peaks,
            data.qvel,
            self._dof,
            self._speed_limit,
            self.speed_ratio,
            self._stretch,
        ):
            self.unstable = True

    def step_forces(self) -> dict[str, float]:
        """:attr:`step_peaks` keyed ``peak_force_<category>`` (N)."""
        return named_forces(self.step_peaks)

    def episode_forces(self) -> dict[str, float]:
        """:attr:`episode_peaks` keyed ``peak_force_<category>`` (N)."""
        return named_forces(self.episode_peaks)

    def audit(self) -> LimitAudit:
        """The episode so far against the safety limits (:class:`LimitAudit`)."""
        joint = int(np.argmax(self.speed_ratio))
        return LimitAudit(float(self.speed_ratio[joint]), joint + 1, float(self._stretch[3]))

    def after_step(self) -> None:
        """Check the simulation state for non-finite values."""
        if not (np.isfinite(self._data.qpos).all() and np.isfinite(self._data.qvel).all()):
            self.unstable = True

    def touching_gripper(self, k: int) -> bool:
        """Whether block ``k`` touches any robot or gripper geom."""
        data = self._data
        ncon = data.ncon
        if not ncon:
            return False
        block = int(self._scene.block_geoms[k])
        robot = self._robot_geoms
        # a loop over the few contacts costs a tenth of numpy's masks over them
        for first, second in data.contact.geom[:ncon].tolist():
            if (first == block and second in robot) or (second == block and first in robot):
                return True
        return False

    def at_rest(self, k: int) -> bool:
        """Whether block ``k`` moves slower than ``REST_SPEED`` (m/s) and ``REST_SPIN`` (rad/s)."""
        dof = self._block_dof[k]
        velocity = self._data.qvel[dof : dof + 6]
        linear, angular = velocity[:3], velocity[3:]
        # math.sqrt of the dot product is np.linalg.norm of a vector, with less overhead
        return (
            math.sqrt(linear.dot(linear)) < REST_SPEED
            and math.sqrt(angular.dot(angular)) < REST_SPIN
        )

    def placed(self, k: int) -> bool:
        """Whether block ``k`` is in its slot now: within 5 mm and 5° of its target pose,
        released (not touching the gripper) and at rest."""
        scene, data = self._scene, self._data
        body = scene.block_bodies[k]
        achieved = np.concatenate([data.xpos[body], data.xquat[body]])
        desired = np.concatenate(scene.target_pose(k))
        facts = {"released": not self.touching_gripper(k), "block_at_rest": self.at_rest(k)}
        return bool(is_success(achieved, desired, facts))
