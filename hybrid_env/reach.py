"""Executing a timed joint path through the Cartesian impedance controller.

As MoveIt drives the impedance controller in the published system, the controller's reference
pose follows the forward kinematics of the timed path, ``FK(q(t))``, with the path's TCP twist
``J(q(t)) q̇(t)`` as feed-forward, and its nullspace configuration follows ``q(t)`` itself, so
the redundant elbow goes where the planner put it. After the path ends the reference holds the
goal until the joints settle within a tolerance or a time-out passes.

Frames and units: world frame; metres, radians, seconds; quaternions (w, x, y, z).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np
import pinocchio as pin

from hybrid_env.control import CartesianImpedanceController
from hybrid_env.scene import Scene
from skills.planning import TimedPath


class ArmSimulation(Protocol):
    """A simulated arm stepped at 1 kHz (the low-level env is one)."""

    scene: Scene
    data: mujoco.MjData
    controller: CartesianImpedanceController

    @property
    def sim_unstable(self) -> bool:
        """Whether the simulation became unstable."""
        ...

    def physics_step(self) -> None:
        """Apply the controller and advance the physics by one timestep."""
        ...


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
    """

    success: bool
    reason: str
    duration: float
    final_joint_error: float
    joint_path: np.ndarray
    peak_velocity_ratio: float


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


def follow_trajectory(
    sim: ArmSimulation,
    trajectory: TimedPath,
    *,
    tolerance: float = 0.01,
    settle_timeout: float = 2.0,
    nullspace_stiffness: float = 40.0,
) -> ReachOutcome:
    """Run ``trajectory`` on the simulated arm through its impedance controller.

    Args:
        sim: the simulated arm (its controller must drive ``scene.robot``'s TCP frame).
        trajectory: the timed joint path (from :class:`skills.planning.JointSpacePlanner`).
        tolerance: success when every joint is within this of the goal (rad) and the joint
            speeds are below 0.05 rad/s.
        settle_timeout: how long (s) to hold the goal reference for the joints to settle.
        nullspace_stiffness: nullspace stiffness (N·m/rad) while following; restored after.
    """
    scene, data, controller = sim.scene, sim.data, sim.controller
    robot = scene.robot
    dt = scene.model.opt.timestep
    times, q_ref, qd_ref = trajectory.sample_uniform(dt)
    pin_data = robot.model.createData()
    positions, quats, twists = reference_path(robot.model, pin_data, robot.tcp_frame, q_ref, qd_ref)
    previous_ns = controller.target("nullspace_stiffness")
    controller.set_nullspace(stiffness=nullspace_stiffness)
    velocity_limit = robot.limits.velocity
    goal = q_ref[-1]
    settle_steps = round(settle_timeout / dt)
    path = np.empty((len(times) + settle_steps, 7))
    peak = 0.0
    steps = 0
    success = False
    reason = ""
    for i in range(len(times) + settle_steps):
        k = min(i, len(times) - 1)
        twist = twists[k] if i < len(times) else np.zeros(6)
        controller.set_reference(positions[k], quats[k], twist)
        controller.set_nullspace(configuration=q_ref[k])
        sim.physics_step()
        q = data.qpos[scene.arm_qpos]
        qd = data.qvel[scene.arm_dof]
        path[i] = q
        steps = i + 1
        peak = max(peak, float(np.max(np.abs(qd) / velocity_limit)))
        if sim.sim_unstable:
            reason = "the simulation became unstable"
            break
        if i >= len(times) - 1:
            error = float(np.max(np.abs(q - goal)))
            if error < tolerance and float(np.max(np.abs(qd))) < 0.05:
                success = True
                reason = f"reached the goal within {error:.4f} rad"
                break
    final_error = float(np.max(np.abs(path[steps - 1] - goal)))
    if not success and not reason:
        reason = (
            f"the joints did not settle within {tolerance} rad of the goal in {settle_timeout} s "
            f"after the path ended (error {final_error:.4f} rad)"
        )
    controller.set_nullspace(stiffness=previous_ns)
    return ReachOutcome(
        success=success,
        reason=reason,
        duration=steps * dt,
        final_joint_error=final_error,
        joint_path=path[:steps].copy(),
        peak_velocity_ratio=peak,
    )
