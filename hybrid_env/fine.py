"""Executing a Cartesian DMP online, in closed loop, as the impedance controller's reference.

The fine option of the published system: the DMP starts from the measured TCP pose and runs
toward the perceived goal position with the demonstrated goal orientation (a position-only
perception gives no orientation, and the DMP keeps the one it learnt). It is integrated at every
1 ms physics step; phase stopping slows the phase when the TCP lags the reference (a person
holding the arm, a contact). Its pose and twist are the controller's reference and feed-forward.
The run ends when the phase has decayed and the TCP is within tolerance of the goal, or at a
time-out.

Frames and units: world frame; metres, radians, seconds; quaternions (w, x, y, z).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hybrid_env.reach import ArmSimulation
from skills.dmp import CartesianDMP


@dataclass(frozen=True)
class FineOutcome:
    """How a DMP run ended.

    Attributes:
        success: the TCP reached the goal within tolerance before the time-out.
        reason: a human-readable account.
        duration: simulated time (s).
        position_error: final TCP distance to the goal position (m).
        orientation_error: final TCP angle to the goal orientation (rad).
        tcp_positions: (T, 3) TCP positions at every physics step (m).
        tcp_quaternions: (T, 4) TCP orientations at every physics step.
        reference_positions: (T, 3) the DMP's reference positions (m).
    """

    success: bool
    reason: str
    duration: float
    position_error: float
    orientation_error: float
    tcp_positions: np.ndarray
    tcp_quaternions: np.ndarray
    reference_positions: np.ndarray


def tcp_pose(sim: ArmSimulation) -> tuple[np.ndarray, np.ndarray]:
    """The simulated TCP's world position (m) and quaternion (w, x, y, z)."""
    site = sim.scene.tcp_site
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, sim.data.site_xmat[site])
    return sim.data.site_xpos[site].copy(), quat


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(2.0 * np.arccos(min(1.0, abs(float(np.dot(a, b))))))


def run_dmp(
    sim: ArmSimulation,
    dmp: CartesianDMP,
    goal_position: np.ndarray | None = None,
    goal_quaternion: np.ndarray | None = None,
    *,
    tau: float | None = None,
    position_tolerance: float = 0.002,
    orientation_tolerance: float = np.radians(1.0),
    timeout: float | None = None,
    position_error_gain: float = 20.0,
    orientation_error_gain: float = 2.0,
) -> FineOutcome:
    """Run ``dmp`` from the current TCP pose to a goal through the impedance controller.

    Args:
        sim: the simulated arm.
        dmp: the fine skill.
        goal_position: goal (m, world); None: the demonstrated goal.
        goal_quaternion: goal orientation; None: the demonstrated goal orientation.
        tau: duration (s); None: the demonstrated one.
        position_tolerance, orientation_tolerance: success thresholds on the TCP (m, rad).
        timeout: give up after this long (s); default ``3 τ``.
        position_error_gain, orientation_error_gain: phase-stopping gains (1/m, 1/rad).
    """
    scene = sim.scene
    dt = scene.model.opt.timestep
    position, quat = tcp_pose(sim)
    state = dmp.begin(
        start_position=position,
        start_quaternion=quat,
        goal_position=goal_position,
        goal_quaternion=goal_quaternion,
        tau=tau,
        position_error_gain=position_error_gain,
        orientation_error_gain=orientation_error_gain,
    )
    limit = 3.0 * state.tau if timeout is None else timeout
    steps = round(limit / dt)
    tcp_p = np.empty((steps, 3))
    tcp_q = np.empty((steps, 4))
    ref_p = np.empty((steps, 3))
    success = False
    reason = ""
    count = 0
    twist = np.empty(6)
    for i in range(steps):
        state = dmp.step(state, dt, actual_position=position, actual_quaternion=quat)
        twist[:3] = state.velocity
        twist[3:] = state.angular_velocity
        sim.controller.set_reference(state.position, state.quaternion, twist)
        sim.physics_step()
        position, quat = tcp_pose(sim)
        tcp_p[i], tcp_q[i], ref_p[i] = position, quat, state.position
        count = i + 1
        if sim.sim_unstable:
            reason = "the simulation became unstable"
            break
        if state.phase < 0.01:
            p_err = float(np.linalg.norm(state.goal_position - position))
            o_err = _angle(state.goal_quaternion, quat)
            if p_err < position_tolerance and o_err < orientation_tolerance:
                success = True
                reason = (
                    f"reached the goal within {p_err * 1e3:.2f} mm and {np.degrees(o_err):.2f} deg"
                )
                break
    p_err = float(np.linalg.norm(state.goal_position - position))
    o_err = _angle(state.goal_quaternion, quat)
    if not reason:
        reason = (
            f"did not reach the goal within {limit:.2f} s: {p_err * 1e3:.2f} mm and "
            f"{np.degrees(o_err):.2f} deg off"
        )
    sim.controller.set_reference(position, quat)
    return FineOutcome(
        success=success,
        reason=reason,
        duration=count * dt,
        position_error=p_err,
        orientation_error=o_err,
        tcp_positions=tcp_p[:count].copy(),
        tcp_quaternions=tcp_q[:count].copy(),
        reference_positions=ref_p[:count].copy(),
    )
