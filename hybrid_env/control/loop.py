"""Running a torque controller on a simulated arm, once per physics step.

:class:`ControlLoop` reads the arm's joint positions and velocities through its joint sensors
(:class:`~hybrid_env.control.sensors.JointSensors`: exact by default, or with a real robot's
encoder and torque-sensor noise), asks the controller for torques and writes them to the arm's
motors (``data.ctrl``), at once or one cycle later (``latency_cycles=1``: the torque computed at
cycle k acts from cycle k+1), directly or through the drives' joint-torque loop
(:class:`~hybrid_env.control.drive.DriveTorqueLoop`: the motor torque is the command plus the
drive's friction estimate). :attr:`ControlLoop.sensed` is what the robot sensed at the last
cycle. The env calls :meth:`ControlLoop.apply` before every ``mj_step``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import mujoco
import numpy as np

from hybrid_env.control.drive import DriveTorqueLoop
from hybrid_env.control.errors import ControllerModelError
from hybrid_env.control.sensors import JointSensors, SensedState, address_index


class TorqueController(Protocol):
    """What :class:`ControlLoop` needs of a controller."""

    @property
    def last_torque(self) -> np.ndarray:
        """The torque commanded at the last cycle (N·m)."""
        ...

    def reset(
        self,
        q: Sequence[float] | np.ndarray,
        qd: Sequence[float] | np.ndarray | None = None,
        *,
        tau: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        """Start from the state ``q`` (rad), ``qd`` (rad/s), torque ``tau`` (N·m)."""
        ...

    def compute(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The joint torques (N·m) for one control cycle."""
        ...


class ArmBinding(Protocol):
    """Where the arm lives in a compiled MuJoCo model (a :class:`hybrid_env.scene.Scene` is one).

    Attributes:
        model: the compiled model.
        arm_qpos: qpos addresses of the arm joints, in the controller's joint order.
        arm_dof: dof addresses of the arm joints.
        arm_actuators: ids of the arm's torque motors (gear 1).
    """

    model: mujoco.MjModel
    arm_qpos: np.ndarray
    arm_dof: np.ndarray
    arm_actuators: np.ndarray


class ControlLoop:
    """A controller bound to the arm of a simulated scene.

    Args:
        scene: the arm's addresses in the model (e.g. a :class:`hybrid_env.scene.Scene`).
        controller: the torque controller (Cartesian, joint impedance, gravity compensation).
        sensors: the arm's joint sensors; ``None`` for exact ones (the simulator's values).
        latency_cycles: control cycles from computing a torque to applying it, 0 or 1.
        drive: the drives' torque loop between the command and the motors; ``None`` writes the
            command to the motors as it is.

    Raises:
        ControllerModelError: the controller's joint count differs from the arm's, the
            addresses do not agree in number, or a latency other than 0 or 1.
    """

    def __init__(
        self,
        scene: ArmBinding,
        controller: TorqueController,
        sensors: JointSensors | None = None,
        latency_cycles: int = 0,
        drive: DriveTorqueLoop | None = None,
    ) -> None:
        n = len(scene.arm_qpos)
        if len(scene.arm_dof) != n or len(scene.arm_actuators) != n:
            raise ControllerModelError(
                f"arm_qpos, arm_dof and arm_actuators must have equal lengths, got {n}, "
                f"{len(scene.arm_dof)}, {len(scene.arm_actuators)}"
            )
        if len(controller.last_torque) != n:
            raise ControllerModelError(
                f"the controller drives {len(controller.last_torque)} joints, the arm has {n}"
            )
        if latency_cycles not in (0, 1):
            raise ControllerModelError(f"latency_cycles must be 0 or 1, got {latency_cycles!r}")
        self._model = scene.model
        self._qpos = address_index(scene.arm_qpos)
        self._dof = address_index(scene.arm_dof)
        self._ctrl = address_index(scene.arm_actuators)
        self.controller = controller
        self.sensors = sensors or JointSensors(scene.model, scene.arm_qpos, scene.arm_dof)
        self.latency_cycles = int(latency_cycles)
        self.drive = drive
        self._addresses = (
            np.ascontiguousarray(scene.arm_qpos, dtype=np.int64),
            np.ascontiguousarray(scene.arm_dof, dtype=np.int64),
            np.ascontiguousarray(scene.arm_actuators, dtype=np.int64),
        )

    @property
    def sensed(self) -> SensedState:
        """What the arm's sensors read at the last cycle (or at :meth:`start`): joint positions
        (rad), velocities (rad/s) and joint-torque-sensor readings (N·m). Its arrays change
        at every cycle; copy them to keep them."""
        return self.sensors.sensed

    @property
    def kernel_addresses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """For a kernel that reads the sensors and writes the torques itself: the arm joints'
        qpos and dof addresses and the motors' ids (int64), where the sensors read the
        simulator's own values (:attr:`JointSensors.simulator_readings`) and torques act at
        once, unchanged by a drive torque loop; else None."""
        if self.latency_cycles or self.drive is not None or not self.sensors.simulator_readings:
            return None
        return self._addresses

    def start(self, data: mujoco.MjData, seed: int = 0) -> None:
        """Take the sensors' first reading of the arm (at rest, e.g. after a reset) and restart
        their noise from ``seed``; the drive's friction estimate starts at zero."""
        self.sensors.start(data, seed)
        if self.drive is not None:
            self.drive.start()

    def state(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """The arm's joint positions (rad) and velocities (rad/s) as the controller knows them,
        copies: the simulator's values with exact sensors, else the last reading (of the last
        cycle or of :meth:`start`)."""
        if self.sensors.exact:
            return data.qpos[self._qpos].copy(), data.qvel[self._dof].copy()
        return self.sensors.sensed.q.copy(), self.sensors.sensed.qd.copy()

    def current(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`state` without the copies, for a reader at every physics step: views of
        ``data`` with exact sensors and consecutive addresses, else the sensors' arrays. Read
        them before the next physics step or reading and never write to them."""
        if self.sensors.exact:
            return data.qpos[self._qpos], data.qvel[self._dof]
        return self.sensors.sensed.q, self.sensors.sensed.qd

    def reset(self, data: mujoco.MjData) -> None:
        """Reset the controller at the arm's current state (it then holds the arm there)."""
        self.controller.reset(*self.state(data))

    def switch(self, controller: TorqueController, data: mujoco.MjData) -> None:
        """Hand over to another controller without a torque jump: it starts from the arm's
        state and from the torque the current controller commanded last."""
        q, qd = self.state(data)
        controller.reset(q, qd, tau=self.controller.last_torque)
        self.controller = controller

    def apply(self, data: mujoco.MjData) -> np.ndarray:
        """Read the sensors, compute the torques and write them to ``data.ctrl`` (with one cycle
        of latency, the torques computed at the last cycle; with a drive torque loop, plus its
        friction estimate).

        Returns:
            The torques computed now (N·m).
        """
        sensed = self.sensors.read(data)
        if self.latency_cycles:
            self._command(data, self.controller.last_torque, sensed)
        tau = self.controller.compute(sensed.q, sensed.qd)
        if not self.latency_cycles:
            self._command(data, tau, sensed)
        return tau

    def _command(self, data: mujoco.MjData, tau: np.ndarray, sensed: SensedState) -> None:
        """Write the controller's torque ``tau`` (N·m) to the motors, through the drive's torque
        loop where there is one."""
        if self.drive is None:
            data.ctrl[self._ctrl] = tau
        else:
            data.ctrl[self._ctrl] = self.drive.motor_torque(tau, data.ctrl[self._ctrl], sensed)

    def step(self, data: mujoco.MjData, n_steps: int = 1) -> np.ndarray:
        """Run ``n_steps`` physics steps, applying the controller before each.

        Returns:
            The torques commanded at the last step (N·m).
        """
        tau = self.controller.last_torque
        for _ in range(n_steps):
            tau = self.apply(data)
            mujoco.mj_step(self._model, data)
        return tau
