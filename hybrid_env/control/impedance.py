"""Cartesian impedance control of a torque-controlled arm, on its Pinocchio model.

The control law, evaluated once per control cycle (every 1 ms physics step), is

.. math::

    τ = J^T\\big(\\mathrm{sat}_{±W}(K e + F_{cmd}) + D(\\dot x_{ref} - \\dot x)\\big)
        + N\\big(K_{ns}(q_{ns} - q) - D_{ns}\\dot q\\big) + C(q, \\dot q)\\dot q + g(q)

followed by the torque-rate limit and the torque saturation of
:class:`~hybrid_env.control.filters.TorqueLimiter`. With no wrench limit ``W`` and no reference
twist this is :math:`τ = J^T(K e − D \\dot x) + N τ_{ns} + C\\dot q + g + J^T F_{cmd}`.

Frames and units: ``J`` is the 6×n Jacobian of the controlled frame (the TCP) in Pinocchio's
``LOCAL_WORLD_ALIGNED`` convention: rows 0-2 map q̇ to the TCP point's linear velocity, rows 3-5
to the angular velocity, both in world axes, so :math:`\\dot x = J\\dot q` (m/s, rad/s) and a
wrench (N, N·m) is applied at the TCP point in world axes. Quaternions are (w, x, y, z).

Pose error ``e`` (6, world axes): :math:`e_{0:3} = p_{ref} - p` (m) and :math:`e_{3:6}` the
rotation vector (axis · angle, rad, ``|e| ≤ π``) of the error quaternion
:math:`q_e = q_{ref} ⊗ q^{-1}`, the world-frame rotation that carries the current orientation onto
the reference (``q_{ref} = q_e ⊗ q``). Antipodal quaternions: when
:math:`q_{ref} · q < 0` (i.e. :math:`w(q_e) < 0`) ``q_e`` is negated, so the shorter of the two
rotations is taken. At a static equilibrium under an external wrench ``F_ext`` at the TCP,
:math:`K e = -F_{ext}` exactly (for a full-rank ``J``), whatever the projector.

Damping ``D`` from the damping ratios ``ζ`` (option ``damping``): ``"inertia"`` (default),
modal damping on the task-space inertia :math:`Λ = (J M^{-1} J^T)^{-1}` that makes ``ζ`` an exact
damping ratio, or ``"unit"``, :math:`D = \\mathrm{diag}(2ζ_i\\sqrt{K_i})` as in the published
controller (Mayr and Salt-Ducaju, JOSS 2024); both are derived in :mod:`hybrid_env.control.damping`.

Nullspace (option ``nullspace_projector``), with :math:`D_{ns}` from ``ζ_{ns}`` like ``D`` (unit:
:math:`2ζ\\sqrt{K_{ns}}` per joint; inertia: :math:`2ζ\\sqrt{K_{ns} m_i}` with the effective
joint inertia :math:`m_i = 1/(M^{-1})_{ii}`, the inertia joint ``i`` feels when the others move
freely):

* ``"dynamic"`` (default): :math:`N = 1 - J^TΛJM^{-1}`, dynamically consistent: nullspace
  torques cause no TCP acceleration (:math:`JM^{-1}Nτ = 0`), so moving the elbow does not disturb
  the TCP. It trusts the model's inertia.
* ``"kinematic"``: :math:`N = 1 - J^T J^{+T}`, :math:`J^+ = J^T(JJ^T)^{-1}`, the published
  controller's projector; it removes nullspace torques that do work on the TCP statically, but
  they still accelerate it, which the Cartesian stiffness must then resist.

:data:`~hybrid_env.control.damping.REGULARISATION` is added to :math:`JM^{-1}J^T` (dynamic
projector), to :math:`JJ^T` (kinematic projector) and to the eigenvalues of ``B`` before they are
inverted, so the law stays bounded at singular configurations.

Implementation (option ``implementation``): ``"compiled"`` (default) evaluates the model's terms
(:mod:`hybrid_env.control.rigid_body`, no Pinocchio call) and the law in one numba kernel per
cycle (:mod:`hybrid_env.control.cartesian_kernel`, compiled once per machine and cached,
:mod:`hybrid_env.control.kernel_cache`); it needs a serial chain of revolute joints.
``"numpy"`` is the Pinocchio, numpy and LAPACK reference implementation it is tested against
(same torques to 1e-9 N·m).

Runtime targets (stiffness, damping ratios, nullspace stiffness, damping ratio and configuration,
reference pose and twist, commanded wrench) are approached by the first-order filters of
:mod:`hybrid_env.control.filters`, one step per call of
:meth:`CartesianImpedanceController.compute` (:mod:`hybrid_env.control.cartesian_targets`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import mujoco
import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from hybrid_env.control.arm_dynamics import chain_arrays
from hybrid_env.control.base import (
    LimitedTorqueController,
    check_controlled_model,
    check_joint_state,
    default_torque_limit,
)
from hybrid_env.control.cartesian_targets import CartesianTargets
from hybrid_env.control.compiled_cartesian import CompiledCartesianLaw
from hybrid_env.control.damping import (
    DAMPING_DESIGNS,
    REGULARISATION,
    DampingDesign,
    modal_damping,
)
from hybrid_env.control.errors import (
    ControlError,
    ControllerModelError,
    check_choice,
    check_finite,
    check_vector,
)
from hybrid_env.control.filters import FilterFactors, TorqueLimiter, slerp_step
from hybrid_env.control.gains import CONTROLLER_DEFAULT_STIFFNESS

NullspaceProjector = Literal["dynamic", "kinematic"]
NULLSPACE_PROJECTORS: tuple[str, ...] = ("dynamic", "kinematic")
Implementation = Literal["compiled", "numpy"]
IMPLEMENTATIONS: tuple[str, ...] = ("compiled", "numpy")


class CartesianImpedanceController(CompiledCartesianLaw, CartesianTargets, LimitedTorqueController):
    """Cartesian impedance controller of one frame of an arm (see the module documentation).

    Use, once per 1 ms physics step (:class:`hybrid_env.control.ControlLoop` does the state
    reading and the ``ctrl`` writing)::

        controller = CartesianImpedanceController(scene.robot.model, scene.robot.tcp_frame)
        loop = ControlLoop(scene, controller)
        loop.reset(data)                     # hold the current pose
        for each step:
            controller.set_reference(p, quat, twist)   # whenever the reference changes
            loop.apply(data)                 # τ into data.ctrl[arm_actuators]
            mujoco.mj_step(model, data)

    Args:
        model: the controller's Pinocchio model (world frame); it may differ from the simulated
            robot (e.g. an unknown payload). Only ``nq == nv`` models; ``"compiled"`` reads its
            chain once, here (:func:`~hybrid_env.control.arm_dynamics.chain_arrays`).
        frame_id: the controlled frame (e.g. :attr:`hybrid_env.robot.Robot.tcp_frame`).
        stiffness: ``K``, 6 values: N/m along world x, y, z in [0, 5000], then N·m/rad about
            world x, y, z in [0, 300].
        damping_ratio: ``ζ``, one number or 6, each >= 0.
        nullspace_stiffness: ``K_ns`` (N·m/rad), one number or one per joint, >= 0.
        nullspace_damping_ratio: ``ζ_ns``, one number or one per joint, >= 0.
        damping: ``"inertia"`` (modal damping on the task inertia) or ``"unit"``
            (``2ζ√K``, the published controller's design).
        nullspace_projector: ``"dynamic"`` or ``"kinematic"``.
        filters: the per-cycle filter factors of the runtime targets.
        delta_tau_max: largest torque change per cycle (N·m per cycle), one number or one per
            joint, > 0; ``inf`` switches the rate limit off.
        max_wrench: limit ``W`` on ``K e + F_cmd`` per axis (N, then N·m), one number or 6,
            > 0; ``inf`` (default) switches it off. Damping is never limited.
        torque_limit: torque saturation (N·m) per joint; default the model's ``effortLimit``
            (the MJCF motors' ctrlrange).
        implementation: ``"compiled"`` (one numba kernel per cycle) or ``"numpy"`` (the
            reference implementation); the torques agree to 1e-9 N·m.

    Raises:
        GainError: a gain or limit out of range or of the wrong shape.
        OptionError: an unknown ``damping``, ``nullspace_projector`` or ``implementation``.
        ControllerModelError: an unsupported model (for ``"compiled"``, any but a serial chain
            of revolute joints) or an unknown frame.
    """

    def __init__(
        self,
        model: pin.Model,
        frame_id: int,
        *,
        stiffness: Sequence[float] | np.ndarray = CONTROLLER_DEFAULT_STIFFNESS,
        damping_ratio: float | Sequence[float] | np.ndarray = 1.0,
        nullspace_stiffness: float | Sequence[float] | np.ndarray = 10.0,
        nullspace_damping_ratio: float | Sequence[float] | np.ndarray = 1.0,
        damping: DampingDesign = "inertia",
        nullspace_projector: NullspaceProjector = "dynamic",
        filters: FilterFactors | None = None,
        delta_tau_max: float | Sequence[float] | np.ndarray = 1.0,
        max_wrench: float | Sequence[float] | np.ndarray = math.inf,
        torque_limit: Sequence[float] | np.ndarray | None = None,
        implementation: Implementation = "compiled",
    ) -> None:
        n = check_controlled_model(model)
        if not 0 <= frame_id < model.nframes:
            raise ControllerModelError(
                f"frame_id must be in [0, {model.nframes - 1}] (the model's frames), got {frame_id}"
            )
        self._model = model
        self._data = model.createData()
        self._frame = frame_id
        self._damping = check_choice("damping", damping, DAMPING_DESIGNS)
        self._projector = check_choice(
            "nullspace_projector", nullspace_projector, NULLSPACE_PROJECTORS
        )
        factors = filters or FilterFactors()
        self._max_wrench = check_vector(
            "max_wrench",
            max_wrench,
            6,
            lower=0.0,
            lower_open=True,
            allow_inf=True,
            unit="N (x, y, z) and N·m (rx, ry, rz)",
        )
        self._limit_wrench = bool(np.any(np.isfinite(self._max_wrench)))
        self._limiter = TorqueLimiter(default_torque_limit(model, torque_limit), delta_tau_max)

        super().__init__(
            n,
            factors,
            stiffness=stiffness,
            damping_ratio=damping_ratio,
            nullspace_stiffness=nullspace_stiffness,
            nullspace_damping_ratio=nullspace_damping_ratio,
        )
        self._initialised = False

        self._error = np.zeros(6)
        self._force = np.zeros(6)
        self._current_quat = np.empty(4)
        self._inverse_quat = np.empty(4)
        self._error_quat = np.empty(4)
        self._rotvec = np.empty(3)
        self._regularisation = REGULARISATION * np.eye(6)
        self._dynamic = self._damping == "inertia" or self._projector == "dynamic"
        self._implementation = check_choice("implementation", implementation, IMPLEMENTATIONS)
        if self._implementation == "compiled":
            self._bind_kernel(chain_arrays(model, frame_id), factors.reference)

    @property
    def frame_id(self) -> int:
        """The controlled frame."""
        return self._frame

    @property
    def damping(self) -> str:
        """The damping design, ``"inertia"`` or ``"unit"``."""
        return self._damping

    @property
    def nullspace_projector(self) -> str:
        """The nullspace projector, ``"dynamic"`` or ``"kinematic"``."""
        return self._projector

    @property
    def implementation(self) -> str:
        """How the law is evaluated, ``"compiled"`` or ``"numpy"``."""
        return self._implementation

    @property
    def max_wrench(self) -> np.ndarray:
        """Limit on ``K e + F_cmd`` per axis (N, then N·m)."""
        return self._max_wrench.copy()

    @property
    def error(self) -> np.ndarray:
        """Pose error ``e`` of the last :meth:`compute` (m, then rad; world axes)."""
        return self._error.copy()

    def reset(
        self,
        q: Sequence[float] | np.ndarray,
        qd: Sequence[float] | np.ndarray | None = None,
        *,
        tau: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        """Hold the arm where it is: reference pose = the frame's pose at ``q``, zero reference
        twist, nullspace configuration ``q``; every filtered value jumps to its target.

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
        pin.framesForwardKinematics(self._model, self._data, q_arr)
        placement = self._data.oMf[self._frame]
        self._target["position"][:] = placement.translation
        mujoco.mju_mat2Quat(self._quat_target, np.ascontiguousarray(placement.rotation).ravel())
        self._target["twist"][:] = 0.0
        self._target["nullspace_configuration"][:] = q_arr
        self._targets.settle()
        self._settle_gains()
        self._quat[:] = self._quat_target
        self._quat_moving = False
        if tau is not None:
            self._limiter.reset(check_finite("tau", tau, self._n, unit="N·m"))
        elif not self._initialised:
            self._limiter.reset(pin.nonLinearEffects(self._model, self._data, q_arr, qd_arr))
        self._initialised = True

    def compute(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """One control cycle: advance the filters and return the torque to command (N·m).

        The first call after construction resets the controller at ``q`` (see :meth:`reset`).
        For speed the state is not validated here.

        Args:
            q: joint positions (rad), a float64 array of shape (n,).
            qd: joint velocities (rad/s), a float64 array of shape (n,).

        Returns:
            The rate-limited, saturated joint torques (N·m), a new array.

        Raises:
            ControlError: the state made the task-space inertia non-finite, or the nullspace
                projection's matrix not positive definite.
        """
        if not self._initialised:
            self.reset(q, qd)
        if self._implementation == "compiled":
            return self._compute_compiled(q, qd)
        if self._gains_moving:
            self._gains.step()
            if self._gains.converged():
                self._settle_gains()
            else:
                self._update_derived_gains()
        self._targets.step()
        if self._quat_moving:
            slerp_step(self._quat, self._quat_target, self._factors.reference, self._rotvec)
            if abs(np.dot(self._quat, self._quat_target)) > 1.0 - 1e-14:
                self._quat[:] = self._quat_target
                self._quat_moving = False
        model, data, frame = self._model, self._data, self._frame
        tau = pin.nonLinearEffects(model, data, q, qd)
        if self._dynamic:
            minv = pin.computeMinverse(model, data, q)
        pin.computeJointJacobians(model, data, q)
        placement = pin.updateFramePlacement(model, data, frame)
        jac = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)

        error = self._error
        np.subtract(self._position, placement.translation, out=error[:3])
        mujoco.mju_mat2Quat(self._current_quat, placement.rotation.ravel())
        mujoco.mju_negQuat(self._inverse_quat, self._current_quat)
        mujoco.mju_mulQuat(self._error_quat, self._quat, self._inverse_quat)
        if self._error_quat[0] < 0.0:
            self._error_quat *= -1.0
        mujoco.mju_quat2Vel(error[3:], self._error_quat, 1.0)

        force = self._force
        np.multiply(self._k, error, out=force)
        force += self._wrench
        if self._limit_wrench:
            np.minimum(force, self._max_wrench, out=force)
            np.maximum(force, -self._max_wrench, out=force)
        velocity_error = self._twist - jac @ qd
        if self._dynamic:
            jm = jac @ minv
            inverse_inertia = jm @ jac.T
        if self._damping == "inertia":
            force += modal_damping(inverse_inertia, self._outer, self._scale, velocity_error)
            ns_damping = self._ns_damping / np.sqrt(minv.diagonal())
        else:
            velocity_error *= self._unit_damping
            force += velocity_error
            ns_damping = self._ns_damping

        ns = self._q_ns - q
        ns *= self._k_ns
        ns -= ns_damping * qd
        if self._projector == "dynamic":
            inverse_inertia += self._regularisation
            _, z, info = lapack.dposv(inverse_inertia, jm @ ns)
        else:
            _, z, info = lapack.dposv(jac @ jac.T + self._regularisation, jac @ ns)
        if info != 0:
            raise ControlError(f"the nullspace projection failed (info {info}) at q = {q.tolist()}")
        force -= z
        tau += jac.T @ force
        tau += ns
        return self._limiter(tau)
