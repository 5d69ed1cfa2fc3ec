"""Joint-space torque controllers: joint impedance, the stiff PD baseline, gravity compensation.

Joint impedance, per joint ``i`` (rad, rad/s, N·m):

.. math::  τ = K(q_{ref} - q) + D(\\dot q_{ref} - \\dot q) + C(q, \\dot q)\\dot q + g(q),

with :math:`D_i = 2ζ_i\\sqrt{K_i m_i}` (``damping="inertia"``, :math:`m_i = 1/(M^{-1}(q))_{ii}` the
effective inertia of joint ``i``) or :math:`D_i = 2ζ_i\\sqrt{K_i}` (``"unit"``).
:func:`position_controller` builds the stiff "position control" baseline from it:
:math:`K_i = ω^2 m_i(q_0)`, a high natural frequency ``ω`` on every joint and no filtering, the way
an industrial position loop holds its path whatever it meets.

Gravity compensation (kinesthetic teaching):
:math:`τ = g(q) + C(q, \\dot q)\\dot q - d \\odot \\dot q` with an optional small damping ``d``.

All of them end with the torque-rate limit and saturation of
:class:`~hybrid_env.control.filters.TorqueLimiter`, like the Cartesian controller.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from hybrid_env.control.base import (
    LimitedTorqueController,
    check_controlled_model,
    check_joint_state,
    default_torque_limit,
)
from hybrid_env.control.damping import DAMPING_DESIGNS, DampingDesign
from hybrid_env.control.errors import check_choice, check_finite, check_scalar, check_vector
from hybrid_env.control.filters import FilterFactors, FirstOrderFilter, TorqueLimiter
from hybrid_env.control.joint_kernel import joint_kernel


class JointImpedanceController(LimitedTorqueController):
    """Joint impedance around a joint reference (see the module documentation).

    Args:
        model: the controller's Pinocchio model (``nq == nv``).
        stiffness: ``K`` (N·m/rad), one number or one per joint, >= 0.
        damping_ratio: ``ζ``, one number or one per joint, >= 0.
        damping: ``"inertia"`` or ``"unit"``.
        filters: filter factors; ``reference`` filters the joint reference and its velocity,
            ``gains`` the stiffness and damping ratios (the other two are unused).
        delta_tau_max: largest torque change per cycle (N·m per cycle), > 0 or ``inf``.
        torque_limit: torque saturation (N·m); default the model's ``effortLimit``.
        implementation: ``"compiled"`` (the law in one numba kernel per cycle,
            :mod:`hybrid_env.control.joint_kernel`) or ``"numpy"`` (the reference
            implementation); the torques agree to 1e-9 N·m.

    Raises:
        GainError: a gain or limit out of range or of the wrong shape.
        OptionError: an unknown ``damping`` or ``implementation``.
        ControllerModelError: an unsupported model.
    """

    def __init__(
        self,
        model: pin.Model,
        *,
        stiffness: float | Sequence[float] | np.ndarray,
        damping_ratio: float | Sequence[float] | np.ndarray = 1.0,
        damping: DampingDesign = "inertia",
        filters: FilterFactors | None = None,
        delta_tau_max: float | Sequence[float] | np.ndarray = 1.0,
        torque_limit: Sequence[float] | np.ndarray | None = None,
        implementation: str = "compiled",
    ) -> None:
        n = check_controlled_model(model)
        self._model = model
        self._data = model.createData()
        self._n = n
        self._damping = check_choice("damping", damping, DAMPING_DESIGNS)
        self._implementation = check_choice("implementation", implementation, ("compiled", "numpy"))
        self._factors = filters or FilterFactors()
        self._limiter = TorqueLimiter(default_torque_limit(model, torque_limit), delta_tau_max)
        gains, reference = self._factors.gains, self._factors.reference
        self._filter = FirstOrderFilter(
            np.concatenate([np.full(2 * n, gains), np.full(2 * n, reference)])
        )
        names = ("stiffness", "damping_ratio", "position", "velocity")
        self._value = {k: self._filter.value[i * n : (i + 1) * n] for i, k in enumerate(names)}
        self._target = {k: self._filter.target[i * n : (i + 1) * n] for i, k in enumerate(names)}
        self.set_stiffness(stiffness)
        self.set_damping_ratio(damping_ratio)
        self._initialised = False
        if self._implementation == "compiled":
            self._kernel = joint_kernel()
            self._kernel_arrays = (self._filter.kernel_arrays, self._limiter.kernel_arrays)
            self._no_minv = np.zeros((n, n))

    @property
    def implementation(self) -> str:
        """How the law is evaluated, ``"compiled"`` or ``"numpy"``."""
        return self._implementation

    def current(self, name: str) -> np.ndarray:
        """The filtered value in use: ``"stiffness"``, ``"damping_ratio"``, ``"position"`` or
        ``"velocity"`` (a copy).

        Raises:
            OptionError: an unknown name.
        """
        return self._value[check_choice("name", name, tuple(self._value))].copy()

    def target(self, name: str) -> np.ndarray:
        """The target a value approaches; names as for :meth:`current` (a copy)."""
        return self._target[check_choice("name", name, tuple(self._target))].copy()

    def set_stiffness(self, stiffness: float | Sequence[float] | np.ndarray) -> None:
        """Set the target joint stiffness ``K`` (N·m/rad), one number or one per joint, >= 0.

        Raises:
            GainError: a wrong shape, or a negative, infinite or NaN stiffness.
        """
        self._target["stiffness"][:] = check_vector(
            "joint stiffness", stiffness, self._n, unit="N·m/rad"
        )

    def set_damping_ratio(self, damping_ratio: float | Sequence[float] | np.ndarray) -> None:
        """Set the target damping ratios ``ζ``, one number or one per joint, >= 0.

        Raises:
            GainError: a wrong shape, or a negative, infinite or NaN ratio.
        """
        self._target["damping_ratio"][:] = check_vector(
            "joint damping_ratio", damping_ratio, self._n
        )

    def set_reference(
        self,
        q: Sequence[float] | np.ndarray,
        qd: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        """Set the target joint reference (rad) and its velocity (rad/s; ``None`` for zero).

        Raises:
            TargetError: a wrong shape or a non-finite entry.
        """
        self._target["position"][:] = check_finite("joint reference", q, self._n, unit="rad")
        self._target["velocity"][:] = (
            0.0
            if qd is None
            else check_finite("joint reference velocity", qd, self._n, unit="rad/s")
        )

    def reset(
        self,
        q: Sequence[float] | np.ndarray,
        qd: Sequence[float] | np.ndarray | None = None,
        *,
        tau: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        """Hold the arm at ``q``: reference ``q`` at rest, every filtered value at its target.

        Args:
            q: joint positions (rad).
            qd: joint velocities (rad/s); ``None`` for zero.
            tau: the torque applied now (N·m), where the rate limit starts from; default the
                last commanded torque if the controller has run, else :math:`g(q) + C\\dot q`.

        Raises:
            JointStateError: ``q`` or ``qd`` of the wrong shape or not finite.
            TargetError: ``tau`` of the wrong shape or not finite.
        """
        q_arr, qd_arr = check_joint_state(q, qd, self._n)
        self._target["position"][:] = q_arr
        self._target["velocity"][:] = 0.0
        self._filter.settle()
        if tau is not None:
            self._limiter.reset(check_finite("tau", tau, self._n, unit="N·m"))
        elif not self._initialised:
            self._limiter.reset(pin.nonLinearEffects(self._model, self._data, q_arr, qd_arr))
        self._initialised = True

    def compute(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """One control cycle: advance the filters and return the torque to command (N·m).

        The first call after construction resets the controller at ``q``; the state is not
        validated here (float64 arrays of shape (n,)).
        """
        if not self._initialised:
            self.reset(q, qd)
        if self._implementation == "compiled":
            bias = pin.nonLinearEffects(self._model, self._data, q, qd)
            inertia = self._damping == "inertia"
            minv = pin.computeMinverse(self._model, self._data, q) if inertia else self._no_minv
            tau = np.empty(self._n)
            self._kernel(q, qd, bias, minv, *self._kernel_arrays, tau, inertia)
            return tau
        self._filter.step()
        value = self._value
        tau = pin.nonLinearEffects(self._model, self._data, q, qd).copy()
        if self._damping == "inertia":
            minv = pin.computeMinverse(self._model, self._data, q)
            damping = 2.0 * np.sqrt(value["stiffness"] / np.diag(minv))
        else:
            damping = 2.0 * np.sqrt(value["stiffness"])
        tau += value["stiffness"] * (value["position"] - q)
        tau += value["damping_ratio"] * damping * (value["velocity"] - qd)
        return self._limiter(tau)


def position_controller(
    model: pin.Model,
    q: Sequence[float] | np.ndarray,
    *,
    natural_frequency: float = 100.0,
    damping_ratio: float = 1.0,
    delta_tau_max: float | Sequence[float] | np.ndarray = math.inf,
    torque_limit: Sequence[float] | np.ndarray | None = None,
) -> JointImpedanceController:
    """The stiff joint PD "position control" baseline: high, inertia-scaled gains, no filtering.

    :math:`K_i = ω^2 m_i(q)` and :math:`D_i = 2ζ ω m_i(q)`, with the effective joint inertias
    :math:`m_i = 1/(M^{-1}(q))_{ii}` at the configuration ``q``; its reference is ``q`` until
    :meth:`JointImpedanceController.set_reference` is called (set ``qd`` for tracking).

    No torque-rate limit by default: once its torques saturate (e.g. pushing on an obstacle), a
    1 N·m-per-cycle limit delays a 100 rad/s loop by several cycles, which makes it oscillate
    violently when it breaks free.

    Args:
        model: the controller's Pinocchio model.
        q: the configuration (rad) the gains are computed at (e.g. the start of the path).
        natural_frequency: ``ω`` (rad/s), > 0; 100 rad/s (16 Hz) is a stiff industrial loop.
        damping_ratio: ``ζ`` >= 0.
        delta_tau_max: largest torque change per cycle (N·m per cycle), > 0 or ``inf``.
        torque_limit: torque saturation (N·m); default the model's ``effortLimit``.

    Raises:
        GainError: a non-positive frequency or an invalid limit.
        JointStateError: an invalid ``q``.
    """
    omega = check_scalar("natural_frequency", natural_frequency, lower_open=True, unit="rad/s")
    q_arr, _ = check_joint_state(q, None, check_controlled_model(model))
    inertia = 1.0 / np.diag(pin.computeMinverse(model, model.createData(), q_arr))
    controller = JointImpedanceController(
        model,
        stiffness=omega**2 * inertia,
        damping_ratio=damping_ratio,
        damping="inertia",
        filters=FilterFactors.unfiltered(),
        delta_tau_max=delta_tau_max,
        torque_limit=torque_limit,
    )
    controller.set_reference(q_arr)
    return controller


class GravityCompensation(LimitedTorqueController):
    """Gravity and Coriolis compensation with optional joint damping, for kinesthetic teaching.

    Args:
        model: the controller's Pinocchio model (``nq == nv``).
        damping: ``d`` (N·m·s/rad), one number or one per joint, >= 0.
        delta_tau_max: largest torque change per cycle (N·m per cycle), > 0 or ``inf``.
        torque_limit: torque saturation (N·m); default the model's ``effortLimit``.

    Raises:
        GainError: a negative damping or an invalid limit.
        ControllerModelError: an unsupported model.
    """

    def __init__(
        self,
        model: pin.Model,
        *,
        damping: float | Sequence[float] | np.ndarray = 0.0,
        delta_tau_max: float | Sequence[float] | np.ndarray = 1.0,
        torque_limit: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        self._n = check_controlled_model(model)
        self._model = model
        self._data = model.createData()
        self._damping = check_vector("damping", damping, self._n, unit="N·m·s/rad")
        self._limiter = TorqueLimiter(default_torque_limit(model, torque_limit), delta_tau_max)
        self._initialised = False

    @property
    def damping(self) -> np.ndarray:
        """The joint damping ``d`` (N·m·s/rad)."""
        return self._damping.copy()

    def reset(
        self,
        q: Sequence[float] | np.ndarray,
        qd: Sequence[float] | np.ndarray | None = None,
        *,
        tau: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        """Start from the state ``q``, ``qd``; ``tau`` as for
        :meth:`JointImpedanceController.reset`.

        Raises:
            JointStateError: ``q`` or ``qd`` of the wrong shape or not finite.
            TargetError: ``tau`` of the wrong shape or not finite.
        """
        q_arr, qd_arr = check_joint_state(q, qd, self._n)
        if tau is not None:
            self._limiter.reset(check_finite("tau", tau, self._n, unit="N·m"))
        elif not self._initialised:
            self._limiter.reset(pin.nonLinearEffects(self._model, self._data, q_arr, qd_arr))
        self._initialised = True

    def compute(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """One control cycle: the torque to command (N·m); the state is not validated."""
        if not self._initialised:
            self.reset(q, qd)
        tau = pin.nonLinearEffects(self._model, self._data, q, qd) - self._damping * qd
        return self._limiter(tau)
