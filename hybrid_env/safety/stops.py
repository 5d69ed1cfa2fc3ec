"""Stops: the record of why the robot stopped, and the braking that STOP 0 and STOP 1 command.

STOP 1 (controlled) decelerates every joint at the configured deceleration ``a`` from its speed
:math:`v_0` when the stop triggered, along its path, and then holds where it came to rest:

.. math::  s = \\min(t, |v_0| / a), \\quad
           q_{ref} = q_0 + v_0 s - \\tfrac12 a\\,\\mathrm{sign}(v_0) s^2, \\quad
           \\dot q_{ref} = v_0 - a\\,\\mathrm{sign}(v_0) s.

STOP 0 (immediate) holds the configuration :math:`q_0` at once. Both track their reference with a
joint impedance (:class:`~hybrid_env.control.JointImpedanceController`) of stiffness
:math:`K_i = ω^2 m_i(q_0)` and critical damping, :math:`m_i` the joint's effective inertia,
unfiltered and without a torque-rate limit, saturating at the joint torque limits: STOP 0's
stiffer ``ω`` makes it brake with the largest torque within the limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from hybrid_env.control import FilterFactors, JointImpedanceController
from hybrid_env.safety.config import StopReactions

REACTIONS: dict[str, str] = {"stop0": "STOP 0", "stop1": "STOP 1"}
"""The stop reactions by their configuration names, and their names on the real controller."""
MONITORS: dict[str, str] = {
    "axis_range": "axis range monitoring",
    "axis_velocity": "axis velocity monitoring",
    "cartesian_velocity": "Cartesian velocity monitoring",
    "axis_torque": "axis torque monitoring",
    "collision": "collision detection",
}
"""The monitors by their configuration names, and their names on the real controller."""


@dataclass(frozen=True)
class SafetyStop:
    """Why and when the safety controller stopped the robot.

    Attributes:
        monitor: the monitor that triggered (a key of :data:`MONITORS`).
        reaction: ``"stop0"`` or ``"stop1"``.
        axis: what exceeded its threshold: ``"joint1"``..``"joint7"`` or ``"tcp"``.
        value: the monitored value when it triggered (in ``unit``).
        limit: the threshold it reached (in ``unit``).
        unit: ``"rad"``, ``"rad/s"``, ``"m/s"``, ``"N·m"`` or ``"N"``.
        time: simulated time of the stop (s).
    """

    monitor: str
    reaction: str
    axis: str
    value: float
    limit: float
    unit: str
    time: float

    @property
    def reason(self) -> str:
        """One line for logs and ``info``, e.g. ``"safety STOP 1 (collision detection):
        joint2 external torque 31.2 N·m reached 30 N·m at t = 2.481 s"``."""
        return (
            f"safety {REACTIONS[self.reaction]} ({MONITORS[self.monitor]}): {self.axis} "
            f"{self.value:.4g} {self.unit} reached {self.limit:.4g} {self.unit} "
            f"at t = {self.time:.3f} s"
        )


class Braking:
    """The torques of STOP 0 and STOP 1 (see the module documentation).

    Args:
        model: the controller's Pinocchio model of the arm (its ``effortLimit`` saturates).
        settings: the configured deceleration and natural frequencies.
        dt: the control period (s).
    """

    def __init__(self, model: pin.Model, settings: StopReactions, dt: float) -> None:
        self._model = model
        self._data = model.createData()
        self._dt = float(dt)
        self._deceleration = float(settings.deceleration)
        self._frequency = {"stop0": settings.stop0_frequency, "stop1": settings.stop1_frequency}
        self._joint = JointImpedanceController(
            model,
            stiffness=0.0,
            filters=FilterFactors.unfiltered(),
            delta_tau_max=math.inf,
        )
        self._q0 = np.zeros(model.nv)
        self._v0 = np.zeros(model.nv)
        self._elapsed = 0.0

    def start(self, reaction: str, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> None:
        """Begin the stop ``reaction`` (``"stop0"``/``"stop1"``) at the state ``q`` (rad),
        ``qd`` (rad/s), from the torque ``tau`` (N·m) applied last."""
        inertia = 1.0 / np.diag(pin.computeMinverse(self._model, self._data, q))
        self._joint.set_stiffness(self._frequency[reaction] ** 2 * inertia)
        self._joint.reset(q, qd, tau=tau)
        self._q0[:] = q
        self._v0[:] = qd if reaction == "stop1" else 0.0
        self._elapsed = 0.0

    def torque(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The braking torque (N·m) for one control cycle at the state ``q``, ``qd``."""
        direction = np.sign(self._v0)
        s = np.minimum(self._elapsed, np.abs(self._v0) / self._deceleration)
        q_ref = self._q0 + self._v0 * s - 0.5 * self._deceleration * direction * s**2
        qd_ref = self._v0 - self._deceleration * direction * s
        self._joint.set_reference(q_ref, qd_ref)
        self._elapsed += self._dt
        return self._joint.compute(q, qd)
