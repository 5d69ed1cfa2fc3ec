"""The arm's joint sensors as its controller reads them: encoders and joint-torque sensors.

:class:`JointSensors` reads the simulated arm's state from ``MjData`` once per control cycle
and gives what a robot of given sensors would measure (:class:`SensedState`):

- joint positions: the true positions plus white noise of ``encoder_noise`` (rad, std);
- joint velocities: the true ones (``velocity_filter=None``), or, as on a robot with no velocity
  sensor, the difference of successive position readings through a first-order filter of that
  time constant (s);
- joint torques: the torque the drive transmits to the link, as the strain-gauge sensors
  behind the iiwa's gears measure it: the motor torque less the joint's damping and Coulomb
  friction (``qfrc_actuator + qfrc_damper`` plus the joint's ``frictionloss`` constraint force,
  where the model has one for an arm joint when the sensors are built), plus white noise of
  ``torque_noise`` (N·m, std). The torques are those of the last physics step (MuJoCo computes
  them before it integrates).

Noise is drawn in blocks of :data:`NOISE_BLOCK` cycles from ``numpy.random.default_rng([seed,
block])``, so the sensors' whole state is numbers (an env copy takes it over) and a seed gives
the same readings in every process. With no noise and measured velocities the readings are the
simulator's own values, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from hybrid_env.control.errors import GainError, check_scalar
from hybrid_env.control.filters import filter_factor

NOISE_BLOCK = 1000
"""Control cycles whose noise is drawn at once (1 s at 1 kHz)."""


@dataclass
class SensedState:
    """What the arm's sensors read at one control cycle (arrays owned by the sensors: copy them
    to keep them past the next cycle).

    Attributes:
        q: joint positions (rad).
        qd: joint velocities (rad/s).
        torque: joint-torque-sensor readings (N·m), the drive's torque on the link.
    """

    q: np.ndarray
    qd: np.ndarray
    torque: np.ndarray


@dataclass
class _Noise:
    """Blocks of standard-normal draws: ``values[i]`` is cycle ``block * NOISE_BLOCK + i``."""

    seed: int = 0
    block: int = -1
    index: int = NOISE_BLOCK
    values: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    def restart(self, seed: int) -> None:
        self.seed, self.block, self.index = int(seed), -1, NOISE_BLOCK

    def next(self, width: int) -> np.ndarray:
        if self.index >= NOISE_BLOCK:
            self.block += 1
            rng = np.random.default_rng([self.seed, self.block])
            self.values = rng.standard_normal((NOISE_BLOCK, width))
            self.index = 0
        row = self.values[self.index]
        self.index += 1
        return row


class JointSensors:
    """The joint encoders and torque sensors of the arm of a compiled model.

    Args:
        model: the compiled model.
        arm_qpos: qpos addresses of the arm joints, in the controller's joint order.
        arm_dof: their dof addresses.
        encoder_noise: std of the position readings (rad), >= 0.
        velocity_filter: time constant (s) of the filtered position difference, >= 0, or
            ``None`` to read the true velocities.
        torque_noise: std of the torque readings (N·m), >= 0.

    Raises:
        GainError: a negative or non-finite noise or time constant.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        arm_qpos: np.ndarray,
        arm_dof: np.ndarray,
        *,
        encoder_noise: float = 0.0,
        velocity_filter: float | None = None,
        torque_noise: float = 0.0,
    ) -> None:
        self._model = model
        self._qpos = address_index(arm_qpos)
        self._dof = address_index(arm_dof)
        n = len(np.asarray(arm_dof))
        self._n = n
        self._friction = bool(np.any(model.dof_frictionloss[self._dof] > 0.0))
        self._encoder_noise = check_scalar("encoder_noise", encoder_noise, unit="rad")
        self._torque_noise = check_scalar("torque_noise", torque_noise, unit="N·m")
        self._noisy = bool(self._encoder_noise or self._torque_noise)
        self._differentiate = velocity_filter is not None
        self._factor = filter_factor(velocity_filter) if velocity_filter is not None else 1.0
        self._dt = float(model.opt.timestep)
        self._previous_q = np.zeros(n)
        self._noise = _Noise()
        self._row = np.zeros(2 * n)
        self.sensed = SensedState(np.zeros(n), np.zeros(n), np.zeros(n))

    @property
    def exact(self) -> bool:
        """Whether positions and velocities are read as the simulator has them."""
        return self._encoder_noise == 0.0 and not self._differentiate

    @property
    def simulator_readings(self) -> bool:
        """Whether every reading is the simulator's own value: no noise, measured velocities and
        no joint friction (the torque readings are ``qfrc_actuator + qfrc_damper``)."""
        return not (self._noisy or self._differentiate or self._friction)

    def start(self, data: mujoco.MjData, seed: int = 0) -> SensedState:
        """Take a first reading of the arm at rest (the velocity estimate starts at the true
        velocity) and restart the noise from ``seed`` (a non-negative integer)."""
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise GainError(f"the sensors' noise seed must be an integer >= 0, got {seed!r}")
        self._noise.restart(seed)
        self._read_position(data)
        self.sensed.qd[:] = data.qvel[self._dof]
        self._previous_q[:] = self.sensed.q
        self._read_torque(data)
        return self.sensed

    def read(self, data: mujoco.MjData) -> SensedState:
        """One control cycle's readings of the arm in ``data``."""
        sensed, dof = self.sensed, self._dof
        self._read_position(data)
        if self._differentiate:
            raw = (sensed.q - self._previous_q) / self._dt
            sensed.qd += self._factor * (raw - sensed.qd)
            self._previous_q[:] = sensed.q
        else:
            sensed.qd[:] = data.qvel[dof]
        np.add(data.qfrc_actuator[dof], data.qfrc_damper[dof], out=sensed.torque)
        if self._friction or self._torque_noise:
            self._add_friction_and_noise(data)
        return sensed

    def _read_position(self, data: mujoco.MjData) -> None:
        self.sensed.q[:] = data.qpos[self._qpos]
        if self._noisy:
            self._row = self._noise.next(2 * self._n)
        if self._encoder_noise:
            self.sensed.q += self._encoder_noise * self._row[: self._n]

    def _read_torque(self, data: mujoco.MjData) -> None:
        np.add(data.qfrc_actuator[self._dof], data.qfrc_damper[self._dof], out=self.sensed.torque)
        self._add_friction_and_noise(data)

    def _add_friction_and_noise(self, data: mujoco.MjData) -> None:
        torque = self.sensed.torque
        if self._friction:
            torque += friction_forces(self._model, data)[self._dof]
        if self._torque_noise:
            torque += self._torque_noise * self._row[self._n :]


def address_index(addresses: np.ndarray) -> slice | np.ndarray:
    """A slice for consecutive addresses (a view, no copy), else the index array itself."""
    arr = np.asarray(addresses, dtype=int)
    if arr.size and np.all(np.diff(arr) == 1):
        return slice(int(arr[0]), int(arr[-1]) + 1)
    return arr


def friction_forces(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The generalised force (N·m or N per dof, length ``model.nv``) of every dof's
    ``frictionloss`` constraint at the last step (the Coulomb friction MuJoCo applied)."""
    forces = np.zeros(model.nv)
    rows = data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF
    np.add.at(forces, data.efc_id[: data.nefc][rows], data.efc_force[: data.nefc][rows])
    return forces
