"""Recording a kinesthetic demonstration: the arm floats in gravity compensation and a hand
guides it.

The env's Cartesian impedance controller hands over (bumplessly, :meth:`ControlLoop.switch`) to
:class:`~hybrid_env.control.GravityCompensation`, ``τ = g(q) + C(q, q̇) q̇ − d q̇``, with a little
joint damping ``d``, and gets the arm back afterwards, holding it where it was left
(:func:`teach`). What is recorded is where the *arm* went: the arm's inertia and damping filter
the hand, so the demonstration follows the hand within millimetres to a few centimetres without
being identical to it (the 10 Hz tremor reaches the TCP attenuated).

Recorded per sample, at :data:`DEFAULT_SAMPLE_RATE` (100 Hz) or more: time (s), TCP position
(m, world), TCP quaternion (w, x, y, z, world), the seven joint positions (rad) and the gripper
command the operator gave (the gripper actuator's ``ctrl``: 1 open, 0 closed by the elastic
band), as a :class:`skills.demonstrations.Demonstration`.

Frames and units: world frame; metres, radians, seconds, newtons; quaternions (w, x, y, z).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from hybrid_env.control import ControlLoop, GravityCompensation
from hybrid_env.reach import ArmSimulation
from hybrid_env.teaching.errors import TeachingError, TeachingSpecError
from hybrid_env.teaching.hand import SimulatedHand
from hybrid_env.teaching.hand_path import HandPath
from skills.demonstrations import Demonstration, RecordingBuffer
from skills.spatial import FloatArray

DEFAULT_SAMPLE_RATE = 100.0
"""Recording rate (Hz) of the TCP pose, joints and gripper."""

MIN_SAMPLE_RATE = 100.0
"""Slowest accepted recording rate (Hz)."""

DEFAULT_JOINT_DAMPING = 2.0
"""Joint damping ``d`` (N·m·s/rad) of the gravity-compensation mode, added to the model's own."""

MAX_LAG = 0.10
"""Largest distance (m) between the TCP and the hand before the teaching is abandoned (the arm
is blocked, e.g. by a contact)."""


class TeachableArm(ArmSimulation, Protocol):
    """A simulated arm whose controller can be swapped (the low-level env is one).

    Attributes:
        model: the compiled MuJoCo model.
        loop: the loop that applies the active controller at every physics step.
    """

    model: mujoco.MjModel
    loop: ControlLoop


@dataclass(frozen=True)
class TeachingResult:
    """A simulated kinesthetic demonstration and how the hand produced it.

    Attributes:
        demonstration: the recorded TCP path (with joints and gripper command).
        hand_position: the hand's position at every recorded sample (N, 3), m, world frame.
        hand_quaternion: the hand's attitude at every recorded sample (N, 4), w-x-y-z.
        peak_force: largest force (N) the hand exerted on the TCP.
        peak_torque: largest torque (N·m) the hand exerted on the TCP.
    """

    demonstration: Demonstration
    hand_position: FloatArray
    hand_quaternion: FloatArray
    peak_force: float
    peak_torque: float


def sample_stride(sim: TeachableArm, sample_rate: float) -> int:
    """Physics steps per recorded sample at ``sample_rate`` (Hz).

    Raises:
        TeachingSpecError: a rate below :data:`MIN_SAMPLE_RATE` or one whose period is not a
            whole number of physics steps.
    """
    dt = float(sim.model.opt.timestep)
    rate = float(sample_rate)
    if not (math.isfinite(rate) and rate >= MIN_SAMPLE_RATE):
        raise TeachingSpecError(
            f"sample_rate must be at least {MIN_SAMPLE_RATE:g} Hz, got {sample_rate!r}"
        )
    stride = 1.0 / (rate * dt)
    if abs(stride - round(stride)) > 1e-9 or round(stride) < 1:
        raise TeachingSpecError(
            f"the sampling period 1/{rate:g} s must be a whole number of {dt} s physics steps "
            "(e.g. 100, 200, 250, 500 or 1000 Hz)"
        )
    return round(stride)


def _tcp_state(sim: TeachableArm, twist: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The TCP position (m) and quaternion of the last forward pass; fills ``twist``."""
    site = sim.scene.tcp_site
    attitude = np.empty(4)
    mujoco.mju_mat2Quat(attitude, sim.data.site_xmat[site])
    mujoco.mj_objectVelocity(sim.model, sim.data, mujoco.mjtObj.mjOBJ_SITE, site, twist, 0)
    return sim.data.site_xpos[site].copy(), attitude


def record_sample(sim: TeachableArm, buffer: RecordingBuffer, t: float) -> None:
    """Append the current state at time ``t`` (s), kinematics brought up to date first: the TCP
    pose (m, w-x-y-z, world), the arm joints (rad) and the gripper command."""
    mujoco.mj_kinematics(sim.model, sim.data)
    scene = sim.scene
    attitude = np.empty(4)
    mujoco.mju_mat2Quat(attitude, sim.data.site_xmat[scene.tcp_site])
    position = sim.data.site_xpos[scene.tcp_site].copy()
    buffer.append(
        t,
        position,
        attitude,
        sim.data.qpos[scene.arm_qpos],
        float(sim.data.ctrl[scene.gripper_actuator]),
    )


def gravity_compensation(sim: TeachableArm, damping: float) -> GravityCompensation:
    """The gravity-compensation controller of ``sim``'s robot with joint damping (N·m·s/rad)."""
    try:
        return GravityCompensation(sim.scene.robot.model, damping=damping)
    except ValueError as exc:
        raise TeachingSpecError(f"joint damping: {exc}") from exc


def teach(
    sim: TeachableArm,
    path: HandPath,
    hand: SimulatedHand | None = None,
    *,
    sample_rate: float = DEFAULT_SAMPLE_RATE,
    joint_damping: float = DEFAULT_JOINT_DAMPING,
) -> TeachingResult:
    """Record a demonstration: the hand guides the arm in gravity-compensation mode.

    The impedance controller hands over to gravity compensation, the hand's wrench
    (:meth:`SimulatedHand.wrench`) acts at the TCP at every physics step, the gripper follows
    the path's command, and the state is recorded every ``1 / sample_rate`` s (the first sample
    before the hand moves). Afterwards the applied forces are cleared and the impedance
    controller takes the arm back where it is.

    Args:
        sim: the simulated arm, at rest where the hand takes hold (the path's start).
        path: the hand path, sampled at the physics timestep.
        hand: the operator's grip; default :class:`SimulatedHand`.
        sample_rate: recording rate (Hz), >= :data:`MIN_SAMPLE_RATE`, a whole number of
            physics steps per sample.
        joint_damping: damping ``d`` (N·m·s/rad) of the gravity-compensation mode.

    Returns:
        The recording and the hand's path at the recorded samples.

    Raises:
        TeachingSpecError: a bad sample rate or damping, or a path of another timestep.
        TeachingError: the simulation became unstable, or the TCP fell :data:`MAX_LAG` behind
            the hand.
    """
    hand = SimulatedHand() if hand is None else hand
    stride = sample_stride(sim, sample_rate)
    dt = float(sim.model.opt.timestep)
    if abs(path.dt - dt) > 1e-12:
        raise TeachingSpecError(f"the hand path has step {path.dt} s, the physics {dt} s")
    compensation = gravity_compensation(sim, joint_damping)
    model, data, scene = sim.model, sim.data, sim.scene
    body = int(model.site_bodyid[scene.tcp_site])
    buffer = RecordingBuffer(
        record_joint_positions=True, record_gripper=True, capacity=len(path) // stride + 2
    )
    twist = np.empty(6)
    peak_force = peak_torque = 0.0
    data.ctrl[scene.gripper_actuator] = path.gripper[0]
    record_sample(sim, buffer, 0.0)
    sim.loop.switch(compensation, data)
    try:
        for k in range(1, len(path)):
            position, attitude = _tcp_state(sim, twist)
            lag = float(np.linalg.norm(path.position[k - 1] - position))
            if lag > MAX_LAG:
                raise TeachingError(
                    f"the TCP is {lag:.3f} m from the hand at t = {(k - 1) * dt:.3f} s "
                    f"(more than {MAX_LAG} m): the arm is blocked"
                )
            force, torque = hand.wrench(position, attitude, twist, path, k)
            peak_force = max(peak_force, float(np.linalg.norm(force)))
            peak_torque = max(peak_torque, float(np.linalg.norm(torque)))
            data.qfrc_applied[:] = 0.0
            mujoco.mj_applyFT(model, data, force, torque, position, body, data.qfrc_applied)
            data.ctrl[scene.gripper_actuator] = path.gripper[k]
            sim.physics_step()
            if sim.sim_unstable:
                raise TeachingError(f"the simulation became unstable at t = {k * dt:.3f} s")
            if k % stride == 0:
                record_sample(sim, buffer, k * dt)
    finally:
        data.qfrc_applied[:] = 0.0
        sim.loop.switch(sim.controller, data)
    samples = np.arange(0, len(path), stride)[: len(buffer)]
    return TeachingResult(
        demonstration=buffer.to_demonstration(normalise=True),
        hand_position=path.position[samples].copy(),
        hand_quaternion=path.quaternion[samples].copy(),
        peak_force=peak_force,
        peak_torque=peak_torque,
    )


def start_at(sim: TeachableArm, q: ArrayLike) -> None:
    """Put the arm at rest at ``q`` (rad), the gripper closed, the blocks in the feeder, and let
    the impedance controller hold it there (reference = the TCP pose at ``q``); the reference
    guard and the safety controller start afresh there (a jump of the arm is no collision).

    Raises:
        TeachingSpecError: ``q`` is not 7 finite joint positions.
    """
    joints = np.asarray(q, dtype=float)
    if joints.shape != (7,) or not np.all(np.isfinite(joints)):
        raise TeachingSpecError(f"q must be 7 finite joint positions (rad), got {joints}")
    scene, data = sim.scene, sim.data
    scene.reset(data, joints)
    if sim.loop.controller is not sim.controller:
        sim.loop.switch(sim.controller, data)
    robot = scene.robot
    zero = np.zeros(7)
    sim.controller.reset(
        joints, zero, tau=pin.nonLinearEffects(robot.model, robot.data, joints, zero)
    )
    sim.guard.reset()
    sim.safety.reset(data)
