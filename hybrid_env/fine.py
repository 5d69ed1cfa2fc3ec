"""Executing a Cartesian DMP online, in closed loop, as the impedance controller's reference.

The fine option of the published system: the DMP starts from the measured TCP pose and runs
toward the perceived goal position with the demonstrated goal orientation (a position-only
perception gives no orientation, and the DMP keeps the one it learnt). It is integrated at every
1 ms physics step; phase stopping slows the phase when the TCP lags the reference (a person
holding the arm, a contact). Its pose and twist are the controller's reference and feed-forward,
set through the env's reference guard. The run ends when the phase has decayed and the TCP is
within tolerance of the goal, at a time-out, or when the guard has held the reference back for
its ``hold_time`` (a goal the arm cannot reach: it has pressed with a bounded force).

Frames and units: world frame; metres, radians, seconds; quaternions (w, x, y, z).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hybrid_env.reach import ArmSimulation
from skills import spatial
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


class DMPFollower:
    """Runs a DMP online, step by step (the fine option's engine).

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

    def __init__(
        self,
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
    ) -> None:
        self.sim = sim
        self.dmp = dmp
        self.dt = sim.scene.model.opt.timestep
        self._position, self._quat = tcp_pose(sim)
        self.state = dmp.begin(
            start_position=self._position,
            start_quaternion=self._quat,
            goal_position=goal_position,
            goal_quaternion=goal_quaternion,
            tau=tau,
            position_error_gain=position_error_gain,
            orientation_error_gain=orientation_error_gain,
        )
        self.position_tolerance = position_tolerance
        self.orientation_tolerance = orientation_tolerance
        self.timeout = 3.0 * self.state.tau if timeout is None else timeout
        steps = round(self.timeout / self.dt)
        self._tcp_p = np.empty((steps, 3))
        self._tcp_q = np.empty((steps, 4))
        self._ref_p = np.empty((steps, 3))
        self._twist = np.empty(6)
        self._count = 0
        self.done = False
        self.outcome: FineOutcome | None = None

    def step(self, n_steps: int) -> FineOutcome | None:
        """Advance up to ``n_steps`` physics steps; the outcome once finished, else None."""
        sim, dmp, twist = self.sim, self.dmp, self._twist
        for _ in range(n_steps):
            if self.done:
                break
            state = dmp.step(
                self.state, self.dt, actual_position=self._position, actual_quaternion=self._quat
            )
            self.state = state
            twist[:3] = state.velocity
            twist[3:] = state.angular_velocity
            sim.set_reference(state.position, state.quaternion, twist)
            sim.physics_step()
            self._position, self._quat = tcp_pose(sim)
            i = self._count
            self._tcp_p[i], self._tcp_q[i], self._ref_p[i] = (
                self._position,
                self._quat,
                state.position,
            )
            self._count = i + 1
            if sim.sim_unstable:
                self._finish(False, "the simulation became unstable")
            elif sim.guard.exceeded:
                self._finish(False, sim.guard.reason)
            elif state.phase < 0.01 and self._errors()[0] < self.position_tolerance:
                p_err, o_err = self._errors()
                if o_err < self.orientation_tolerance:
                    self._finish(
                        True,
                        f"reached the goal within {p_err * 1e3:.2f} mm and "
                        f"{np.degrees(o_err):.2f} deg",
                    )
            if not self.done and self._count >= len(self._tcp_p):
                p_err, o_err = self._errors()
                self._finish(
                    False,
                    f"did not reach the goal within {self.timeout:.2f} s: {p_err * 1e3:.2f} mm "
                    f"and {np.degrees(o_err):.2f} deg off",
                )
        return self.outcome

    def _errors(self) -> tuple[float, float]:
        p_err = float(np.linalg.norm(self.state.goal_position - self._position))
        return p_err, float(spatial.angle_between(self.state.goal_quaternion, self._quat))

    def _finish(self, success: bool, reason: str) -> None:
        self.done = True
        self.sim.set_reference(self._position, self._quat)
        p_err, o_err = self._errors()
        count = self._count
        self.outcome = FineOutcome(
            success=success,
            reason=reason,
            duration=count * self.dt,
            position_error=p_err,
            orientation_error=o_err,
            tcp_positions=self._tcp_p[:count].copy(),
            tcp_quaternions=self._tcp_q[:count].copy(),
            reference_positions=self._ref_p[:count].copy(),
        )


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
    """Run ``dmp`` from the current TCP pose to its goal (see :class:`DMPFollower`)."""
    follower = DMPFollower(
        sim,
        dmp,
        goal_position,
        goal_quaternion,
        tau=tau,
        position_tolerance=position_tolerance,
        orientation_tolerance=orientation_tolerance,
        timeout=timeout,
        position_error_gain=position_error_gain,
        orientation_error_gain=orientation_error_gain,
    )
    outcome = None
    while outcome is None:
        outcome = follower.step(1000)
    return outcome
