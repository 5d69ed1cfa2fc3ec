"""External joint torques and the TCP wrench from a generalised-momentum observer.

The observer of De Luca and Mattone (ICRA 2003; De Luca, Albu-Schäffer, Haddadin and Hirzinger,
IROS 2006) uses only what the robot itself knows: the torque it commanded, its joint positions
and velocities, and its own dynamic model (the controller's Pinocchio model, never the
simulator's contacts). With the generalised momentum :math:`p = M(q)\\dot q`, the dynamics
:math:`\\dot p = τ + τ_{ext} + C(q, \\dot q)^T\\dot q - g(q) - d \\odot \\dot q` (``d`` the
model's joint damping) give the residual

.. math::  r = K_O\\Big(p(t) - p(0) - \\int_0^t \\big(τ + C^T\\dot q - g - d \\odot \\dot q
           + r\\big)\\,ds\\Big),

which follows the external torque as a first-order lag, :math:`\\dot r = K_O(τ_{ext} - r)`
(time constant :math:`1/K_O`). The TCP wrench is the least-squares solution of
:math:`J^T(q) F = r` (:math:`F = (J^T)^+ r`), with :math:`J` the TCP Jacobian in the world
frame: force (N) and moment (N·m) at the TCP, world axes.

The estimate passes the velocity readings' noise straight on (:math:`K_O M(q)\\dot q`): on a
robot that derives its velocities from noisy encoders it is several newtons at the TCP. The
collision monitors read it as it is (their reaction time is the point); what the fine skills
feel contacts with (:attr:`MomentumObserver.filtered_wrench`) may go through a first-order
filter of its own (``filter_time``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from hybrid_env.control.filters import filter_factor


class MomentumObserver:
    """The generalised-momentum observer of the arm (see the module documentation).

    Args:
        model: the controller's Pinocchio model of the arm.
        tcp_frame: its TCP frame id.
        gain: :math:`K_O` (1/s), the same on every joint.
        dt: the control period (s).
        filter_time: the time constant (s) of the first-order filter of
            :attr:`filtered_tau_ext`; None: no filter (it is :attr:`tau_ext`).

    Attributes:
        tau_ext: the external joint torque estimate (N·m), updated by :meth:`update` (or the
            safety kernel, then :meth:`filter`).
        filtered_tau_ext: ``tau_ext`` through the filter (N·m), updated by :meth:`filter`.

    Raises:
        GainError: a negative or non-finite ``filter_time``.
    """

    def __init__(
        self,
        model: pin.Model,
        tcp_frame: int,
        gain: float,
        dt: float,
        filter_time: float | None = None,
    ) -> None:
        self._model = model
        self._data = model.createData()
        self._frame = tcp_frame
        self._damping = np.array(model.damping)
        self._gain = float(gain)
        self._dt = float(dt)
        self.tau_ext = np.zeros(model.nv)
        self._filter = None if filter_time is None else filter_factor(filter_time, dt)
        self.filtered_tau_ext = self.tau_ext if self._filter is None else np.zeros(model.nv)
        self._momentum0 = np.zeros(model.nv)
        self._integral = np.zeros(model.nv)
        self._rate = np.zeros(model.nv)
        self._jacobian = np.zeros((6, model.nv))
        self._mass = np.zeros((model.nv, model.nv))
        self._lower = np.tril_indices(model.nv, -1)

    @property
    def wrench(self) -> np.ndarray:
        """The external wrench at the TCP (6: force N, moment N·m; world axes) that explains
        :attr:`tau_ext` best (least squares, :math:`(J^T)^+ τ_{ext}`)."""
        return np.linalg.lstsq(self._jacobian.T, self.tau_ext, rcond=None)[0]

    @property
    def filtered_wrench(self) -> np.ndarray:
        """The TCP wrench (6: N, N·m; world axes) that explains :attr:`filtered_tau_ext` best:
        what the fine skills feel contacts with (:attr:`wrench` without a filter)."""
        return np.linalg.lstsq(self._jacobian.T, self.filtered_tau_ext, rcond=None)[0]

    @property
    def filtered(self) -> bool:
        """Whether :attr:`filtered_tau_ext` goes through a filter (:meth:`filter` must then run
        after every update)."""
        return self._filter is not None

    def filter(self) -> None:
        """Advance :attr:`filtered_tau_ext` by one control cycle toward :attr:`tau_ext` (nothing
        without a filter)."""
        if self._filter is not None:
            self.filtered_tau_ext += self._filter * (self.tau_ext - self.filtered_tau_ext)

    @property
    def jacobian(self) -> np.ndarray:
        """The TCP Jacobian (6, 7; linear then angular, world axes) at the last update (a copy)."""
        return self._jacobian.copy()

    def tcp_twist(self, qd: np.ndarray) -> np.ndarray:
        """The TCP twist (6: linear m/s, angular rad/s; world axes) at the joint velocities ``qd``
        (rad/s), with the Jacobian of the last update."""
        return self._jacobian @ qd

    @property
    def kernel_arrays(self) -> tuple[tuple[np.ndarray, ...], np.ndarray, np.ndarray]:
        """The observer's own arrays (not copies) for :func:`hybrid_env.safety.kernel.
        safety_cycle`: (joint damping, integral, ``tau_ext``, start momentum, momentum rate),
        the stored Jacobian and the stored mass matrix."""
        return (
            (self._damping, self._integral, self.tau_ext, self._momentum0, self._rate),
            self._jacobian,
            self._mass,
        )

    @property
    def gain(self) -> float:
        """:math:`K_O` (1/s)."""
        return self._gain

    def reset(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Start at the state ``q`` (rad), ``qd`` (rad/s) with a zero estimate."""
        self.tau_ext[:] = 0.0
        self.filtered_tau_ext[:] = 0.0
        self._integral[:] = 0.0
        self._terms(q, qd)
        self._momentum0[:] = self._mass @ qd

    def update(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> None:
        """One control cycle at the measured state ``q`` (rad), ``qd`` (rad/s); ``tau`` (N·m) is
        the torque applied over the cycle that led to this state."""
        self._integral += (tau + self._rate + self.tau_ext) * self._dt
        self._terms(q, qd)
        self.tau_ext[:] = self._gain * (self._mass @ qd - self._momentum0 - self._integral)

    def _terms(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Mass matrix, Jacobian and the momentum rate without the torques,
        :math:`C^T\\dot q - g - d \\odot \\dot q`, at ``q``, ``qd``."""
        model, data = self._model, self._data
        mass = self._mass
        mass[:] = pin.crba(model, data, q)
        mass[self._lower] = mass.T[self._lower]
        coriolis = pin.computeCoriolisMatrix(model, data, q, qd)
        gravity = pin.computeGeneralizedGravity(model, data, q)
        self._rate[:] = coriolis.T @ qd - gravity - self._damping * qd
        self._jacobian[:] = pin.computeFrameJacobian(
            model, data, q, self._frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
