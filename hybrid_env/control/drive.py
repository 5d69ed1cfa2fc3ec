"""The drives' joint-torque loop: friction compensation from the link-side torque sensors.

A real iiwa's drives do not apply the commanded torque open loop: each closes a torque loop on
its link-side torque sensor, so that the link feels a small part of the gear's friction
(Albu-Schäffer, Ott and Hirzinger, IJRR 2007, for the DLR/KUKA LWR). :class:`DriveTorqueLoop`
is that loop in the form of a disturbance observer on the measured joint torque. Per joint and
per 1 ms cycle k, with :math:`τ_{m,k-1}` the motor torque the drive applied over the last cycle,
:math:`τ_{s,k}` the torque sensor's reading of it (one physics step old) and :math:`\\dot q_{s,k}`
the sensed velocity,

.. math::

    \\hat d_k = \\hat d_{k-1}
        + α\\,\\big(τ_{m,k-1} - τ_{s,k} - d\\,\\dot q_{s,k} - \\hat d_{k-1}\\big),
    \\qquad τ_{m,k} = \\mathrm{sat}(τ_{c,k} + \\hat d_k),

with :math:`τ_{c,k}` the controller's command, :math:`α = 1 - e^{-Δt/T}` and ``sat`` the motor's
torque limit. The sensor reads the motor torque less everything the transmission loses,
:math:`τ_s = τ_m - d_{true}\\dot q - f + n`; the drive subtracts the loss its nominal model
explains — the joint damping ``d`` of the controller's model (the MJCF's, which the impedance
design and the momentum observer also hold) — and cancels the rest: Coulomb friction, viscous
friction beyond ``d``, whatever the sensor shows. The link then sees
:math:`τ_c - d\\,\\dot q`, as on the ideal robot, within the estimate's lag and noise.

Gain and stability. The estimate is a first-order low-pass (time constant ``T``, 5 ms on the
realistic robot) of a measured signal; the one-cycle delay is the sensor's.

- Sliding: Coulomb friction is :math:`F_c\\,\\mathrm{sign}(\\dot q)`, independent of the motor
  torque, so :math:`\\hat d` is a stable filter (pole :math:`1 - α` in (0, 1)) of an external
  signal. The viscous part closes a loop through the velocity: the joint's loss becomes
  :math:`(d_{true} - Δd\\,G(z))\\,\\dot q` with :math:`G = α z^{-1}/(1 - (1-α)z^{-1})`,
  :math:`|G| \\le 1` and :math:`Δd = d_{true} - d`; its real part stays above
  :math:`d_{true} - Δd = d > 0` at every frequency: the compensated joint stays passive.
- Stuck: the friction force is whatever holds the joint, :math:`f = τ_m - h` (``h`` the other
  link torques), so :math:`τ_m - τ_s = τ_m - h` and the update reduces to
  :math:`\\hat d_k = \\hat d_{k-1} + α(τ_{c,k-1} - h)`: the estimate integrates the controller's
  net (spring) torque :math:`K e` — it neither grows nor decays on its own (the one-cycle delay
  is exactly the sensor's, so :math:`\\hat d` cancels itself) — until the joint breaks away.
  The static error a spring K leaves against Coulomb friction, up to :math:`F_c/K` without the
  loop, thus shrinks to what the sensor noise leaves: the noise (std σ) random-walks the
  estimate by :math:`ασ\\sqrt N` over N cycles while the error drifts it by :math:`αNKe`, which
  balance within the friction band :math:`2F_c` at :math:`Ke \\approx ασ^2/(2F_c)`: 5e-4 to
  5e-3 N·m for σ = 0.1 N·m and F_c = 1.6 to 0.2 N·m. Measured (joint impedance, 40 N·m/rad,
  :mod:`tests.hybrid_env.control.test_drive`): at most 3.1 % of :math:`F_c/K`, more than this
  estimate (the friction is MuJoCo's soft constraint, and the joints are coupled), against
  3-96 % without the loop.
- Noise: sliding, the estimate carries :math:`σ\\sqrt{α/(2-α)}` of the sensor noise (0.03 N·m
  at T = 5 ms) into the motor torque; sticking, it wanders inside the friction band (0.09 to
  0.25 N·m std at rest), which the friction absorbs: the torque on the link varies by the
  sensor's own noise only.

The drive reads the motor torque it applied from ``data.ctrl`` before the new command replaces
it (what acted over the last step, also when the safety controller's braking wrote it),
saturated at the motor's torque limit.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hybrid_env.control.errors import check_scalar, check_vector
from hybrid_env.control.filters import filter_factor
from hybrid_env.control.sensors import SensedState


class DriveTorqueLoop:
    """The joint-torque loops of the arm's drives (see the module documentation).

    Args:
        damping: the nominal joint damping (N·m·s/rad, per joint) of the controller's model,
            which the drive leaves to the link.
        torque_limit: the motors' torque limits (N·m, per joint, > 0).
        time_constant: the estimate's time constant ``T`` (s, > 0).
        dt: the control period (s).

    Raises:
        GainError: a damping or limit of the wrong shape, negative or non-finite, or a time
            constant that is not positive and finite.

    Attributes:
        estimate: the friction estimate :math:`\\hat d` (N·m, per joint) the drive adds.
    """

    def __init__(
        self,
        damping: np.ndarray,
        torque_limit: np.ndarray,
        time_constant: float,
        dt: float = 0.001,
    ) -> None:
        n = len(np.asarray(damping))
        self._damping = check_vector("damping", damping, n, unit="N·m·s/rad", scalar_ok=False)
        self._limit = check_vector(
            "torque_limit", torque_limit, n, lower_open=True, unit="N·m", scalar_ok=False
        )
        time_constant = check_scalar("time_constant", time_constant, lower_open=True, unit="s")
        self._alpha = filter_factor(time_constant, dt)
        self._loss = np.zeros(n)
        self._motor = np.zeros(n)
        self.estimate = np.zeros(n)

    @property
    def factor(self) -> float:
        """The estimate's per-cycle factor :math:`α = 1 - e^{-Δt/T}`."""
        return self._alpha

    def start(self) -> None:
        """Start an episode with a zero estimate."""
        self.estimate[:] = 0.0

    def motor_torque(
        self, command: np.ndarray, applied: np.ndarray, sensed: SensedState
    ) -> np.ndarray:
        """One cycle of the loop: update the estimate and return the motor torque.

        Args:
            command: the controller's torque for this cycle (N·m).
            applied: the motor torque of the last cycle (N·m, the arm's ``data.ctrl``).
            sensed: this cycle's readings (torque of the last physics step, velocity).

        Returns:
            The motor torque :math:`\\mathrm{sat}(τ_c + \\hat d)` (N·m), an array of the loop's.
        """
        np.clip(applied, -self._limit, self._limit, out=self._loss)
        self._loss -= sensed.torque
        self._loss -= self._damping * sensed.qd
        self.estimate += self._alpha * (self._loss - self.estimate)
        np.add(command, self.estimate, out=self._motor)
        np.clip(self._motor, -self._limit, self._limit, out=self._motor)
        return self._motor


def drive_torque_loop(
    model: mujoco.MjModel,
    arm_actuators: np.ndarray,
    damping: np.ndarray,
    time_constant: float,
) -> DriveTorqueLoop:
    """The drives' torque loop of the arm of a compiled model: torque limits from the motors'
    ``ctrlrange`` (gear 1), the nominal ``damping`` (N·m·s/rad) of the controller's model."""
    limit = model.actuator_ctrlrange[np.asarray(arm_actuators), 1]
    return DriveTorqueLoop(damping, limit, time_constant, float(model.opt.timestep))
