"""The parameters of the simulated robot that its controller does not know, and their effect on
the compiled MuJoCo model.

The controller computes on the Pinocchio model built from the same MJCF as the simulated arm
(:mod:`hybrid_env.robot`): without a :class:`RobotModel` the two agree to rounding. A realistic
robot differs from its model as a real iiwa does; what was chosen, and where its order of
magnitude comes from:

- Coulomb friction, 0.5 % of each joint's torque limit (1.6 N·m on the iiwa 14's joints 1-2,
  0.2 N·m on the wrist): identifications of the iiwa's joint friction (Stürz, Affolter and
  Smith, IFAC 2017; Xu et al., IEEE Access 2020) find about 1 N·m on the large joints and
  tenths of one on the wrist.
- Viscous friction, 0.3 % of the torque limit per rad/s (0.96 N·m·s/rad on joints 1-2), added
  to the MJCF's joint damping: the same identifications find 0.1 to 1 N·m·s/rad.
- Encoder noise, 1e-5 rad (std, white): a motor-side encoder of 2^14 counts behind a 1:100 to
  1:160 harmonic drive resolves 2.4e-6 to 3.8e-6 rad; the transmission's periodic deflection
  (Chawda and Niemeyer, ICRA 2017) is larger and not modelled.
- Velocity: the difference of the noisy positions through a first-order filter of 2 ms; the
  iiwa has no velocity sensor.
- Joint-torque-sensor noise, 0.1 N·m (std, white): the order of the measured-torque ripple of
  the iiwa's strain-gauge sensors (Chawda and Niemeyer, ICRA 2017).
- Latency, one 1 ms cycle: the torque computed at cycle k acts from cycle k+1, as a command
  sent to the robot over FRI.
- Payload mismatch, 0.2 kg 6 cm behind the TCP on its axis: a tool-load entry off by about a
  fifth of the 0.9 kg gripper (cables, an adapter plate).
- The drives' joint-torque loop, as on the real iiwa (torque-controlled LWR: Albu-Schäffer,
  Ott and Hirzinger, IJRR 2007): each drive adds to the command a 5 ms first-order estimate of
  its friction from its commanded and sensed torque
  (:class:`hybrid_env.control.drive.DriveTorqueLoop`), so that the link feels what the
  controller's model expects. It uses only the drive's own readings and the model's nominal
  damping, never the friction parameters above.
- The contact sense's filter, 20 ms: the momentum observer passes the velocity noise on at its
  gain (:math:`K_O M(q)\\dot q`, 2.5-2.8 N std of TCP force at rest), against the fine skills' 3 N
  contact threshold; the skills read the estimate through a first-order filter of 20 ms
  (:attr:`hybrid_env.safety.observer.MomentumObserver.filtered_wrench`), the collision monitors
  read it unfiltered.

The values are this project's choices of those orders, not an identified robot.
Friction is MuJoCo's: Coulomb as the joint's ``frictionloss`` (a soft constraint that also
holds the joint below it, as stiction), viscous as extra joint ``damping``; the payload is added
to the body carrying the TCP with :func:`hybrid_env.control.add_mujoco_payload`.
"""

from __future__ import annotations

from typing import Annotated, Literal

import mujoco
import numpy as np
import pinocchio as pin
from pydantic import Field

from hybrid_env.control import (
    ArmBinding,
    ControlLoop,
    JointSensors,
    add_mujoco_payload,
)
from hybrid_env.control.base import LimitedTorqueController
from hybrid_env.control.drive import drive_torque_loop
from hybrid_env.errors import HybridEnvError
from skills.schema import StrictModel, validate

ROBOT_MODELS: tuple[str, ...] = ("ideal", "realistic")
"""The named robot models: the simulated robot is the controller's model, or a real one."""
COULOMB_FRACTION = 0.005
"""Coulomb friction of the realistic robot as a fraction of each joint's torque limit (1)."""
VISCOUS_FRACTION = 0.003
"""Viscous friction of the realistic robot: the fraction of each joint's torque limit per rad/s
(s), added to the MJCF's joint damping."""
ENCODER_NOISE = 1e-5
"""Standard deviation of the realistic robot's joint-position readings (rad)."""
VELOCITY_FILTER = 0.002
"""Time constant (s) of the first-order filter on the realistic robot's position differences."""
TORQUE_NOISE = 0.1
"""Standard deviation of the realistic robot's joint-torque-sensor readings (N·m)."""
PAYLOAD_MASS = 0.2
"""Mass (kg) on the realistic robot's flange that its controller's model lacks."""
PAYLOAD_COM = (0.0, 0.0, -0.06)
"""Centre of that payload (m) in the TCP frame: 6 cm behind the TCP on its axis."""
DRIVE_TORQUE_FILTER = 0.005
"""Time constant (s) of the realistic robot's drive friction estimate (5 cycles: while a joint
slides, 0.03 N·m of the 0.1 N·m sensor noise reaches its motor; see
:mod:`hybrid_env.control.drive`)."""
ESTIMATE_FILTER = 0.02
"""Time constant (s) of the filter on the realistic robot's external-wrench estimate as its fine
skills feel contacts with it (:class:`hybrid_env.safety.controller.SafetyController`)."""

NonNegative = Annotated[float, Field(ge=0.0)]
Positive = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]


class RobotModelError(HybridEnvError, ValueError):
    """An unknown robot model name or invalid robot-model parameters."""


class RobotModel(StrictModel, frozen=True):
    """How the simulated robot differs from its controller's model (see the module table).

    Attributes:
        name: a label (``"ideal"``, ``"realistic"`` or one's own).
        coulomb_fraction: Coulomb friction per joint as a fraction of its torque limit.
        viscous_fraction: viscous friction per joint (N·m·s/rad) as a fraction of its torque
            limit (N·m) per rad/s; added to the joint damping of the MJCF.
        encoder_noise: std of the joint-position readings (rad).
        velocity: ``"measured"`` (the true joint velocities) or ``"filtered_difference"``
            (differences of the position readings through a first-order filter).
        velocity_filter: that filter's time constant (s).
        torque_noise: std of the joint-torque-sensor readings (N·m).
        latency_cycles: control cycles between computing a torque and applying it (0 or 1).
        payload_mass: mass (kg) fixed to the TCP's body, unknown to the controller.
        payload_com: its centre (m) in the TCP frame.
        drive_torque_filter: the time constant (s, > 0) of the drives' friction estimate from
            their torque sensors (:class:`hybrid_env.control.drive.DriveTorqueLoop`), or
            ``None`` for drives that apply the command open loop.
        estimate_filter: the time constant (s, > 0) of the first-order filter on the safety
            controller's external-wrench estimate as the fine skills read it, or ``None``
            (unfiltered; the collision monitors always read it unfiltered).
    """

    name: str = "ideal"
    coulomb_fraction: NonNegative = 0.0
    viscous_fraction: NonNegative = 0.0
    encoder_noise: NonNegative = 0.0
    velocity: Literal["measured", "filtered_difference"] = "measured"
    velocity_filter: NonNegative = 0.0
    torque_noise: NonNegative = 0.0
    latency_cycles: Annotated[int, Field(ge=0, le=1)] = 0
    payload_mass: NonNegative = 0.0
    payload_com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    drive_torque_filter: Positive | None = None
    estimate_filter: Positive | None = None

    @property
    def exact_sensing(self) -> bool:
        """Whether the controller reads the true joint state and its torque acts at once."""
        return (
            self.encoder_noise == 0.0 and self.velocity == "measured" and self.latency_cycles == 0
        )


IDEAL = RobotModel()
"""The simulated robot is its controller's model: exact state, no friction beyond the MJCF's
damping, no latency, no payload."""
REALISTIC = RobotModel(
    name="realistic",
    coulomb_fraction=COULOMB_FRACTION,
    viscous_fraction=VISCOUS_FRACTION,
    encoder_noise=ENCODER_NOISE,
    velocity="filtered_difference",
    velocity_filter=VELOCITY_FILTER,
    torque_noise=TORQUE_NOISE,
    latency_cycles=1,
    payload_mass=PAYLOAD_MASS,
    payload_com=PAYLOAD_COM,
    drive_torque_filter=DRIVE_TORQUE_FILTER,
    estimate_filter=ESTIMATE_FILTER,
)
"""The realistic robot of the module table."""


def robot_model(value: str | RobotModel | dict[str, object]) -> RobotModel:
    """The robot model of a name (:data:`ROBOT_MODELS`), a :class:`RobotModel`, or its fields.

    Raises:
        RobotModelError: an unknown name, or fields out of their ranges (the message names
            the field, the value and what is accepted).
    """
    if isinstance(value, RobotModel):
        return value
    if isinstance(value, str):
        named = {"ideal": IDEAL, "realistic": REALISTIC}
        if value not in named:
            raise RobotModelError(
                f"unknown robot_model {value!r}; accepted: {', '.join(ROBOT_MODELS)}, or a "
                "RobotModel"
            )
        return named[value]
    if isinstance(value, dict):
        return validate(RobotModel, value, "robot_model", RobotModelError)
    raise RobotModelError(
        f"robot_model must be one of {', '.join(ROBOT_MODELS)}, a RobotModel or its fields, "
        f"got {value!r}"
    )


def apply_robot_model(
    model: mujoco.MjModel,
    arm_dof: np.ndarray,
    arm_actuators: np.ndarray,
    tcp_site: int,
    robot: RobotModel,
) -> None:
    """Give the compiled work cell the robot's friction and payload, in place.

    Args:
        model: the compiled model.
        arm_dof: dof addresses of the arm joints.
        arm_actuators: ids of their torque motors (gear 1; ``ctrlrange`` is the torque limit).
        tcp_site: the TCP site; the payload is fixed to its body.
        robot: the robot model (:data:`IDEAL` leaves the model as it is).
    """
    limit = model.actuator_ctrlrange[arm_actuators, 1]
    if robot.coulomb_fraction > 0.0:
        model.dof_frictionloss[arm_dof] = robot.coulomb_fraction * limit
    if robot.viscous_fraction > 0.0:
        model.dof_damping[arm_dof] += robot.viscous_fraction * limit
    if robot.payload_mass > 0.0:
        rotation = np.empty(9)
        mujoco.mju_quat2Mat(rotation, model.site_quat[tcp_site])
        com = model.site_pos[tcp_site] + rotation.reshape(3, 3) @ np.asarray(robot.payload_com)
        add_mujoco_payload(model, int(model.site_bodyid[tcp_site]), robot.payload_mass, com)


def control_loop(
    scene: ArmBinding, controller: LimitedTorqueController, robot: RobotModel
) -> ControlLoop:
    """A control loop of ``controller`` on the arm of ``scene`` with the robot's joint sensors
    (encoder and torque-sensor noise, derived velocities), latency and drive torque loop (its
    nominal damping the controller's model's)."""
    sensors = JointSensors(
        scene.model,
        scene.arm_qpos,
        scene.arm_dof,
        encoder_noise=robot.encoder_noise,
        velocity_filter=robot.velocity_filter if robot.velocity == "filtered_difference" else None,
        torque_noise=robot.torque_noise,
    )
    drive = None
    if robot.drive_torque_filter is not None:
        drive = drive_torque_loop(
            scene.model,
            scene.arm_actuators,
            np.array(controller.model.damping),
            robot.drive_torque_filter,
        )
    return ControlLoop(scene, controller, sensors, robot.latency_cycles, drive)


def sensor_seed(robot: RobotModel, rng: np.random.Generator) -> int:
    """The seed of an episode's sensor noise, drawn from ``rng`` for a robot with noisy sensors
    only (so an ideal robot's episode draws exactly what it drew before), else 0."""
    if robot.encoder_noise == 0.0 and robot.torque_noise == 0.0:
        return 0
    return int(rng.integers(2**63))


def power_up(
    loop: ControlLoop, controller: LimitedTorqueController, data: mujoco.MjData, seed: int
) -> None:
    """Start an episode's control as after power-up: the loop's sensors take their first
    reading (noise from ``seed``) and ``controller`` starts at the sensed state, its torque-rate
    limit from the holding torque of its model there."""
    loop.start(data, seed)
    q, qd = loop.state(data)
    model = controller.model
    controller.reset(q, qd, tau=pin.nonLinearEffects(model, pin.Data(model), q, qd))
