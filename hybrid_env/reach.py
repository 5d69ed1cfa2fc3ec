"""Executing a timed joint path through the Cartesian impedance controller.

As MoveIt drives the impedance controller in the published system, the controller's reference
pose follows the forward kinematics of the timed path, ``FK(q(t))``, with the path's TCP twist
``J(q(t)) q̇(t)`` as feed-forward, and its nullspace configuration follows ``q(t)`` itself, so
the redundant elbow goes where the planner put it. After the path ends the reference holds the
goal until the joints settle within a tolerance or a time-out passes.

A path through the iiwa's elbow or wrist singularity (joint 4 or joint 6 changes sign or comes
within :data:`SINGULAR_ANGLE` of zero) cannot be followed in Cartesian space: at the elbow
singularity the two elbow branches have the same TCP pose and the controller may take the other
one (seen in 5 of 50 random reaches, ending 2.5 rad from the goal); near the wrist singularity
the Cartesian controller drives joints 5 and 7 past their velocity limits (1.39 × once in 50).
Such a path is followed by the joint impedance controller instead
(:class:`~hybrid_env.control.JointImpedanceController` tracking ``q(t)``, ``q̇(t)``), with a
bumpless hand-over in both directions.

Settling is judged in joint space (every joint within the tolerance of the goal, joint speeds
below :data:`SETTLED_SPEED`). The Cartesian controller regulates the TCP pose and holds the
redundant elbow only through its weak nullspace stiffness, so near a stretched elbow (joint 4
within about 0.3 rad of zero, as an arm dragged by hand is often left) the joints creep at
0.04 rad/s and stay 0.05-0.1 rad off the goal (joint 4 most) with the TCP 2-3 mm away: such a
reach times out. With ``hold="joint"`` the joint impedance controller takes over, bumplessly, once
the path has been followed and holds the goal configuration while the joints settle (what
``scripts.move_to`` asks, to reach any stored configuration, a taught one included); the
default ``hold="path"`` keeps the controller that followed the path, as the options' reaches do.

The reference goes through the env's reference guard (:mod:`hybrid_env.control.guard`), which
judges the path sample's TCP pose (on the joint-space path too): while it holds a sample back
the path waits there (time scaling: the sample advances once the arm has caught up, and the
joint reference stays at the last sample the guard passed). A reach whose reference the guard
has held back for its ``hold_time`` without a break fails with the guard's reason, and so does
one that the guard held back so often that it took :data:`PATH_TIME_LIMIT` times its duration.

Frames and units: world frame; metres, radians, seconds; quaternions (w, x, y, z).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np
import pinocchio as pin

from hybrid_env.control import CartesianImpedanceController, ControlLoop, JointImpedanceController
from hybrid_env.control.errors import check_choice
from hybrid_env.control.guard import GuardedReference, ReferenceGuard
from hybrid_env.control.reference_stream import ReferenceStream
from hybrid_env.safety import SafetyController
from hybrid_env.scene import Scene
from skills.planning import TimedPath


class ArmSimulation(Protocol):
    """A simulated arm stepped at 1 kHz (the low-level env is one)."""

    scene: Scene
    data: mujoco.MjData
    controller: CartesianImpedanceController
    loop: ControlLoop
    guard: ReferenceGuard
    safety: SafetyController

    @property
    def sim_unstable(self) -> bool:
        """Whether the simulation became unstable."""
        ...

    def set_reference(
        self, position: np.ndarray, quaternion: np.ndarray, twist: np.ndarray | None = None
    ) -> GuardedReference:
        """Set the controller's reference through :attr:`guard`."""
        ...

    def physics_step(self) -> None:
        """Apply the controller and advance the physics by one timestep."""
        ...

    def follow_reference(
        self, stream: ReferenceStream, first: int, record: tuple[np.ndarray, np.ndarray]
    ) -> int:
        """Physics steps along ``stream`` in one call, as many as it can of ``len(record[0])``
        (:meth:`hybrid_env.envs.assembly.IiwaBlockAssemblyEnv.follow_reference`)."""
        ...


SINGULAR_ANGLE = 0.1
"""Joint-4 or joint-6 angle (rad) below which a path counts as passing the elbow or wrist
singularity."""

JOINT_STIFFNESS = np.array([800.0, 800.0, 500.0, 500.0, 200.0, 100.0, 100.0])
"""Joint impedance stiffness (N·m/rad) for paths through a singularity and for holding the goal
with ``hold="joint"``."""

SETTLED_SPEED = 0.05
"""Largest joint speed (rad/s) of an arm that has settled at the goal."""

PATH_TIME_LIMIT = 3
"""How many times its planned duration a path may take when the guard holds it back (the path
waits while the guard limits); beyond that the reach fails."""

_STEP_HOOKS = frozenset({"physics_step", "set_reference"})
"""The sim's methods a stream does the work of: replaced on the instance (a recording, a
probe), they must run at every step, so the path is followed one step at a time."""

HOLDS: tuple[str, ...] = ("path", "joint")
"""What holds the goal after the path: the controller that followed it, or the joint impedance
controller."""


def passes_singularity(q: np.ndarray) -> bool:
    """Whether a joint path (T, 7) takes joint 4 (elbow) or joint 6 (wrist) within
    :data:`SINGULAR_ANGLE` of zero, or across it."""
    joints = q[:, [3, 5]]
    near = np.abs(joints) < SINGULAR_ANGLE
    crossing = np.sign(joints[1:]) != np.sign(joints[:-1])
    return bool(np.any(near) or np.any(crossing))


@dataclass(frozen=True)
class ReachOutcome:
    """How a reach ended.

    Attributes:
        success: the joints settled within the tolerance of the goal.
        reason: a human-readable account.
        duration: simulated time (s) from start to settling or time-out.
        final_joint_error: largest absolute joint error (rad) at the end.
        joint_path: (T, 7) joint positions (rad) recorded at every physics step.
        peak_velocity_ratio: largest |q̇_i| / velocity limit_i seen during the reach.
        joint_space: whether the joint impedance controller followed the path (it passes a
            singularity), rather than the Cartesian one.
    """

    success: bool
    reason: str
    duration: float
    final_joint_error: float
    joint_path: np.ndarray
    peak_velocity_ratio: float
    joint_space: bool = False


def reference_path(
    model: pin.Model, data: pin.Data, frame: int, q: np.ndarray, qd: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """TCP positions (T, 3), quaternions (T, 4) and twists (T, 6) along a joint path.

    Args:
        model, data, frame: a Pinocchio model (world frame), its data and the TCP frame id.
        q, qd: (T, n) joint positions (rad) and velocities (rad/s).
    """
    count = len(q)
    positions = np.empty((count, 3))
    quats = np.empty((count, 4))
    twists = np.empty((count, 6))
    for i in range(count):
        pin.forwardKinematics(model, data, q[i])
        placement = pin.updateFramePlacement(model, data, frame)
        positions[i] = placement.translation
        mujoco.mju_mat2Quat(quats[i], np.ascontiguousarray(placement.rotation).ravel())
        jacobian = pin.computeFrameJacobian(model, data, q[i], frame, pin.LOCAL_WORLD_ALIGNED)
        twists[i] = jacobian @ qd[i]
    return positions, quats, twists


class TrajectoryFollower:
    """Follows a timed joint path step by step (the reach option's engine).

    Args:
        sim: the simulated arm (its controller must drive ``scene.robot``'s TCP frame).
        trajectory: the timed joint path (from :class:`skills.planning.JointSpacePlanner`).
        tolerance: success when every joint is within this of the goal (rad) and the joint
            speeds are below :data:`SETTLED_SPEED`.
        settle_timeout: how long (s) to hold the goal reference for the joints to settle.
        nullspace_stiffness: nullspace stiffness (N·m/rad) while following; restored at the end.
        hold: what holds the goal after the path (:data:`HOLDS`, see the module documentation):
            ``"path"``, the controller that followed it, or ``"joint"``, the joint impedance
            controller (:data:`JOINT_STIFFNESS`).

    Raises:
        hybrid_env.control.errors.OptionError: ``hold`` is not one of :data:`HOLDS`.
    """

    def __init__(
        self,
        sim: ArmSimulation,
        trajectory: TimedPath,
        *,
        tolerance: float = 0.01,
        settle_timeout: float = 2.0,
        nullspace_stiffness: float = 40.0,
        hold: str = "path",
    ) -> None:
        check_choice("hold", hold, HOLDS)
        self.sim = sim
        robot = sim.scene.robot
        dt = sim.scene.model.opt.timestep
        self.dt = dt
        _, self._q_ref, self._qd_ref = trajectory.sample_uniform(dt)
        qd_ref = self._qd_ref
        pin_data = robot.model.createData()
        self._positions, self._quats, self._twists = reference_path(
            robot.model, pin_data, robot.tcp_frame, self._q_ref, qd_ref
        )
        self._stream = ReferenceStream(self._positions, self._quats, self._twists, self._q_ref)
        self.tolerance = tolerance
        self.settle_timeout = settle_timeout
        self._previous_ns = sim.controller.target("nullspace_stiffness")
        sim.controller.set_nullspace(stiffness=nullspace_stiffness)
        self._velocity_limit = robot.limits.velocity
        self._goal = self._q_ref[-1]
        self._settle_steps = round(settle_timeout / dt)
        self._total = PATH_TIME_LIMIT * len(self._q_ref) + self._settle_steps
        self._path = np.empty((self._total, 7))
        self._speeds = np.empty((self._total, 7))
        self._index = 0
        self._cursor = 0
        self._ended: int | None = None
        self._peak = 0.0
        self.done = False
        self.outcome: ReachOutcome | None = None
        self.joint_space = passes_singularity(self._q_ref)
        self._joint: JointImpedanceController | None = None
        if self.joint_space:
            self._joint = JointImpedanceController(robot.model, stiffness=JOINT_STIFFNESS)
            sim.loop.switch(self._joint, sim.data)
        self._passed = 0
        self._holder: JointImpedanceController | None = None
        if hold == "joint" and self._joint is None:
            self._holder = JointImpedanceController(robot.model, stiffness=JOINT_STIFFNESS)

    def step(self, n_steps: int) -> ReachOutcome | None:
        """Advance up to ``n_steps`` physics steps; the outcome once finished, else None.

        While the Cartesian controller follows the path and the guard passes its samples, the
        steps run in compiled calls (:meth:`ArmSimulation.follow_reference`, the same
        simulation to the bit as one ``set_reference`` and ``physics_step`` per step)."""
        left = n_steps
        while left > 0 and not self.done:
            done = self._follow(left)
            left -= done or self._step_one()
        return self.outcome

    def _follow(self, most: int) -> int:
        """Up to ``most`` steps along the path in compiled calls, with the bookkeeping of
        :meth:`_step_one`; the steps run (0 where none could)."""
        if (
            self._joint is not None
            or self._ended is not None
            or self.sim.guard.limiting
            or any(map(vars(self.sim).__contains__, _STEP_HOOKS))
        ):
            return 0
        i, k = self._index, self._cursor
        path_length = len(self._q_ref)
        count = min(most, path_length - k, self._total - i)
        rows = slice(i, i + count)
        done = self.sim.follow_reference(self._stream, k, (self._path[rows], self._speeds[rows]))
        if not done:
            return 0
        self._index = i + done
        self._cursor = min(k + done, path_length - 1)
        if k + done == path_length:
            self._ended = i + done - 1
        speeds = self._speeds[i : i + done]
        self._peak = max(self._peak, (np.abs(speeds) / self._velocity_limit).max().item())
        self._check(self._path[i + done - 1].copy(), speeds[-1].copy())
        return done

    def _step_one(self) -> int:
        """One physics step with the reference set sample by sample; returns 1."""
        sim, scene, data = self.sim, self.sim.scene, self.sim.data
        controller = sim.controller
        path_length = len(self._q_ref)
        zero = np.zeros(6)
        i, k = self._index, self._cursor
        moving = self._ended is None
        if not moving and self._holder is not None:
            self._joint, self._holder = self._holder, None
            sim.loop.switch(self._joint, data)
        if self._joint is not None:
            self._joint_reference(k, moving)
        else:
            sim.set_reference(
                self._positions[k], self._quats[k], self._twists[k] if moving else zero
            )
            controller.set_nullspace(configuration=self._q_ref[k])
        sim.physics_step()
        q = data.qpos[scene.arm_qpos]
        qd = data.qvel[scene.arm_dof]
        self._path[i] = q
        self._index = i + 1
        if not sim.guard.limiting:
            self._cursor = min(k + 1, path_length - 1)
            if k == path_length - 1 and self._ended is None:
                self._ended = i
        self._peak = max(self._peak, (np.abs(qd) / self._velocity_limit).max().item())
        self._check(q, qd)
        return 1

    def _check(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Finish after a physics step if the reach is over (joints at the arm's state ``q``,
        ``qd``; rad, rad/s)."""
        sim, ended = self.sim, self._ended
        if sim.sim_unstable:
            self._finish(False, "the simulation became unstable")
        elif sim.safety.reason is not None:
            self._finish(False, sim.safety.reason)
        elif sim.guard.exceeded:
            self._finish(False, sim.guard.reason)
        elif ended is not None:
            error = float(np.max(np.abs(q - self._goal)))
            if error < self.tolerance and float(np.max(np.abs(qd))) < SETTLED_SPEED:
                self._finish(True, f"reached the goal within {error:.4f} rad")
            elif self._index - ended >= self._settle_steps or self._index >= self._total:
                self._finish(
                    False,
                    f"the joints did not settle within {self.tolerance} rad of the goal in "
                    f"{self.settle_timeout} s after the path ended (error {error:.4f} rad)",
                )
        elif self._index >= self._total:
            self._finish(
                False,
                f"the guard held the path back so often that it had not ended after "
                f"{PATH_TIME_LIMIT} times its duration",
            )

    def _joint_reference(self, k: int, moving: bool) -> None:
        """Set the joint controller's reference to path sample ``k``, unless the guard holds
        the sample's TCP pose back: then it stays at the last sample the guard passed (the
        guarded pose goes to the idle Cartesian controller, which a switch resets) and the
        path waits at ``k`` until the arm has caught up."""
        assert self._joint is not None
        self.sim.set_reference(self._positions[k], self._quats[k])
        if not self.sim.guard.limiting:
            self._passed = k
        held = self._passed != k
        qd = self._qd_ref[k] if moving and not held else None
        self._joint.set_reference(self._q_ref[self._passed], qd)

    def _finish(self, success: bool, reason: str) -> None:
        self.done = True
        if self._joint is not None:
            self.sim.loop.switch(self.sim.controller, self.sim.data)
        self.sim.controller.set_nullspace(stiffness=self._previous_ns)
        steps = self._index
        self.outcome = ReachOutcome(
            success=success,
            reason=reason,
            duration=steps * self.dt,
            final_joint_error=float(np.max(np.abs(self._path[steps - 1] - self._goal))),
            joint_path=self._path[:steps].copy(),
            peak_velocity_ratio=self._peak,
            joint_space=self.joint_space,
        )


def follow_trajectory(
    sim: ArmSimulation,
    trajectory: TimedPath,
    *,
    tolerance: float = 0.01,
    settle_timeout: float = 2.0,
    nullspace_stiffness: float = 40.0,
    hold: str = "path",
) -> ReachOutcome:
    """Run ``trajectory`` to the end on the simulated arm (see :class:`TrajectoryFollower`)."""
    follower = TrajectoryFollower(
        sim,
        trajectory,
        tolerance=tolerance,
        settle_timeout=settle_timeout,
        nullspace_stiffness=nullspace_stiffness,
        hold=hold,
    )
    outcome = None
    while outcome is None:
        outcome = follower.step(1000)
    return outcome
