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

Damping ``D`` from the damping ratios ``ζ`` (option ``damping``):

* ``"unit"``: :math:`D = \\mathrm{diag}(2ζ_i\\sqrt{K_i})`, the design of the published
  controller (Mayr and Salt-Ducaju, JOSS 2024). It is critically damped for a unit task-space
  mass only; the iiwa's translational task inertia is several kg, so ``ζ = 1`` is underdamped.
* ``"inertia"``: modal damping on the task-space inertia
  :math:`Λ = (J M^{-1} J^T)^{-1}`. With the generalised eigenvectors ``Φ`` of
  :math:`K φ = λ Λ φ` (:math:`Φ^TΛΦ = 1`, :math:`Φ^T K Φ = \\mathrm{diag}(λ)`),
  :math:`D_1 = 2\\,ΛΦ\\,\\mathrm{diag}(\\sqrt{λ})\\,Φ^TΛ` damps every mode of
  :math:`Λ\\ddot x + D\\dot x + K x = 0` critically, and
  :math:`D = \\mathrm{diag}(\\sqrt{ζ})\\,D_1\\,\\mathrm{diag}(\\sqrt{ζ})`: exact damping ratio ``ζ``
  for uniform ratios, an axis scaling otherwise; symmetric positive semi-definite always. It is
  evaluated in the closed form :math:`D_1 = 2K^{1/2}B^{-1/2}K^{1/2}`,
  :math:`B = K^{1/2}JM^{-1}J^TK^{1/2}` (one 6×6 symmetric eigendecomposition, no ``Λ``). This
  is what makes ``ζ`` mean what it says, hence the default; with ``"unit"`` a 5 cm step at
  1000 N/m overshoots by about 25 %.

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

:data:`REGULARISATION` is added to :math:`JM^{-1}J^T` (dynamic projector), to :math:`JJ^T`
(kinematic projector) and to the eigenvalues of ``B`` before they are inverted, so the law stays
bounded at singular configurations.

Runtime targets (stiffness, damping ratios, nullspace stiffness, damping ratio and configuration,
reference pose and twist, commanded wrench) are approached by the first-order filters of
:mod:`hybrid_env.control.filters`, one step per call of
:meth:`CartesianImpedanceController.compute`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import mujoco
import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from hybrid_env.control.base import LimitedTorqueController
from hybrid_env.control.errors import (
    ControlError,
    ControllerModelError,
    GainError,
    JointStateError,
    TargetError,
    check_choice,
    check_finite,
    check_vector,
)
from hybrid_env.control.filters import FilterFactors, FirstOrderFilter, TorqueLimiter, slerp_step

DampingDesign = Literal["unit", "inertia"]
NullspaceProjector = Literal["dynamic", "kinematic"]
DAMPING_DESIGNS: tuple[str, ...] = ("unit", "inertia")
NULLSPACE_PROJECTORS: tuple[str, ...] = ("dynamic", "kinematic")
MAX_TRANSLATIONAL_STIFFNESS = 5000.0
"""Largest accepted translational stiffness (N/m), the LBR iiwa's Cartesian impedance range."""
MAX_ROTATIONAL_STIFFNESS = 300.0
"""Largest accepted rotational stiffness (N·m/rad), the LBR iiwa's Cartesian impedance range."""
DEFAULT_STIFFNESS = (1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0)
"""Default stiffness: N/m along world x, y, z, then N·m/rad about world x, y, z."""
REGULARISATION = 1e-6
"""Added to J M⁻¹ Jᵀ, J Jᵀ and the eigenvalues of K^½ J M⁻¹ Jᵀ K^½ before inversion."""


def check_joint_state(
    q: Sequence[float] | np.ndarray, qd: Sequence[float] | np.ndarray | None, nv: int
) -> tuple[np.ndarray, np.ndarray]:
    """Validate joint positions (rad) and velocities (rad/s; ``None`` for zero) of ``nv`` joints.

    Raises:
        JointStateError: a wrong shape or a non-finite entry.
    """
    q_arr = check_finite("q", q, nv, unit="rad", error=JointStateError)
    qd_arr = (
        np.zeros(nv)
        if qd is None
        else check_finite("qd", qd, nv, unit="rad/s", error=JointStateError)
    )
    return q_arr, qd_arr


def check_controlled_model(model: pin.Model) -> int:
    """Return the number of joints of ``model`` after checking the controllers can drive it.

    Raises:
        ControllerModelError: a model whose configuration and velocity sizes differ (only
            one-degree-of-freedom joints such as revolute ones are supported).
    """
    if model.nq != model.nv or model.nv == 0:
        raise ControllerModelError(
            f"model {model.name!r} needs nq == nv > 0 (revolute or prismatic joints only), "
            f"got nq = {model.nq}, nv = {model.nv}"
        )
    return model.nv


def default_torque_limit(
    model: pin.Model, torque_limit: Sequence[float] | np.ndarray | None
) -> np.ndarray:
    """The torque limits (N·m): ``torque_limit`` if given, else the model's ``effortLimit``.

    Raises:
        GainError: not one positive finite limit per joint.
    """
    return check_vector(
        "torque_limit",
        model.effortLimit if torque_limit is None else torque_limit,
        model.nv,
        lower=0.0,
        lower_open=True,
        unit="N·m",
        scalar_ok=False,
    )


class CartesianImpedanceController(LimitedTorqueController):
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
            robot (e.g. an unknown payload). Only ``nq == nv`` models.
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

    Raises:
        GainError: a gain or limit out of range or of the wrong shape.
        OptionError: an unknown ``damping`` or ``nullspace_projector``.
        ControllerModelError: an unsupported model or an unknown frame.
    """

    def __init__(
        self,
        model: pin.Model,
        frame_id: int,
        *,
        stiffness: Sequence[float] | np.ndarray = DEFAULT_STIFFNESS,
        damping_ratio: float | Sequence[float] | np.ndarray = 1.0,
        nullspace_stiffness: float | Sequence[float] | np.ndarray = 10.0,
        nullspace_damping_ratio: float | Sequence[float] | np.ndarray = 1.0,
        damping: DampingDesign = "inertia",
        nullspace_projector: NullspaceProjector = "dynamic",
        filters: FilterFactors | None = None,
        delta_tau_max: float | Sequence[float] | np.ndarray = 1.0,
        max_wrench: float | Sequence[float] | np.ndarray = math.inf,
        torque_limit: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        n = check_controlled_model(model)
        if not 0 <= frame_id < model.nframes:
            raise ControllerModelError(
                f"frame_id must be in [0, {model.nframes - 1}] (the model's frames), got {frame_id}"
            )
        self._model = model
        self._data = model.createData()
        self._frame = frame_id
        self._n = n
        self._damping = check_choice("damping", damping, DAMPING_DESIGNS)
        self._projector = check_choice(
            "nullspace_projector", nullspace_projector, NULLSPACE_PROJECTORS
        )
        self._factors = filters or FilterFactors()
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

        gains = {
            "stiffness": 6,
            "damping_ratio": 6,
            "nullspace_stiffness": n,
            "nullspace_damping_ratio": n,
        }
        targets = {
            "nullspace_configuration": (n, self._factors.nullspace),
            "wrench": (6, self._factors.wrench),
            "position": (3, self._factors.reference),
            "twist": (6, self._factors.reference),
        }
        self._gains = FirstOrderFilter(np.full(sum(gains.values()), self._factors.gains))
        self._targets = FirstOrderFilter(
            np.concatenate([np.full(size, factor) for size, factor in targets.values()])
        )
        self._value: dict[str, np.ndarray] = {}
        self._target: dict[str, np.ndarray] = {}
        self._lay_out(self._gains, gains)
        self._lay_out(self._targets, {name: size for name, (size, _) in targets.items()})
        self._k = self._value["stiffness"]
        self._k_ns = self._value["nullspace_stiffness"]
        self._q_ns = self._value["nullspace_configuration"]
        self._wrench = self._value["wrench"]
        self._position = self._value["position"]
        self._twist = self._value["twist"]
        self._quat = np.array([1.0, 0.0, 0.0, 0.0])
        self._quat_target = self._quat.copy()
        self._quat_moving = False

        self._outer = np.zeros((6, 6))
        self._scale = np.zeros(6)
        self._unit_damping = np.zeros(6)
        self._ns_damping = np.zeros(n)
        self.set_stiffness(stiffness)
        self.set_damping_ratio(damping_ratio)
        self.set_nullspace(stiffness=nullspace_stiffness, damping_ratio=nullspace_damping_ratio)
        self._settle_gains()
        self._initialised = False

        self._error = np.zeros(6)
        self._force = np.zeros(6)
        self._current_quat = np.empty(4)
        self._inverse_quat = np.empty(4)
        self._error_quat = np.empty(4)
        self._rotvec = np.empty(3)
        self._regularisation = REGULARISATION * np.eye(6)
        self._dynamic = self._damping == "inertia" or self._projector == "dynamic"

    def _lay_out(self, flat: FirstOrderFilter, sizes: dict[str, int]) -> None:
        """Name consecutive views of a filter's value and target vectors."""
        start = 0
        for name, size in sizes.items():
            self._value[name] = flat.value[start : start + size]
            self._target[name] = flat.target[start : start + size]
            start += size

    def _update_derived_gains(self) -> None:
        """Recompute the quantities that depend on the gains only (done while they move)."""
        k, ratio = self._k, self._value["damping_ratio"]
        root = np.sqrt(k)
        np.outer(root, root, out=self._outer)
        np.sqrt(2.0 * ratio * k, out=self._scale)
        np.multiply(2.0 * ratio, root, out=self._unit_damping)
        np.multiply(
            2.0 * self._value["nullspace_damping_ratio"], np.sqrt(self._k_ns), out=self._ns_damping
        )

    def _settle_gains(self) -> None:
        """Put every gain at its target and stop filtering them."""
        self._gains.settle()
        self._gains_moving = False
        self._update_derived_gains()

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
    def filters(self) -> FilterFactors:
        """The per-cycle filter factors."""
        return self._factors

    @property
    def max_wrench(self) -> np.ndarray:
        """Limit on ``K e + F_cmd`` per axis (N, then N·m)."""
        return self._max_wrench.copy()

    def current(self, name: str) -> np.ndarray:
        """The filtered value now in use of a runtime target (a copy).

        Args:
            name: ``"stiffness"``, ``"damping_ratio"``, ``"nullspace_stiffness"``,
                ``"nullspace_damping_ratio"``, ``"nullspace_configuration"``, ``"wrench"``,
                ``"position"``, ``"twist"`` or ``"quaternion"``.

        Raises:
            OptionError: an unknown name.
        """
        if name == "quaternion":
            return self._quat.copy()
        return self._value[check_choice("name", name, (*self._value, "quaternion"))].copy()

    def target(self, name: str) -> np.ndarray:
        """The target a runtime value approaches (a copy); names as for :meth:`current`."""
        if name == "quaternion":
            return self._quat_target.copy()
        return self._target[check_choice("name", name, (*self._target, "quaternion"))].copy()

    @property
    def error(self) -> np.ndarray:
        """Pose error ``e`` of the last :meth:`compute` (m, then rad; world axes)."""
        return self._error.copy()

    def set_stiffness(self, stiffness: Sequence[float] | np.ndarray) -> None:
        """Set the target stiffness ``K``: N/m along world x, y, z, then N·m/rad about them.

        Raises:
            GainError: not 6 values, or one outside [0, 5000] N/m resp. [0, 300] N·m/rad.
        """
        accepted = (
            "stiffness must be 6 numbers: N/m in [0, 5000] along world x, y, z, then N·m/rad in "
            "[0, 300] about world x, y, z"
        )
        try:
            k = np.array(stiffness, dtype=float)
        except (TypeError, ValueError) as exc:
            raise GainError(f"{accepted}; got {stiffness!r}") from exc
        if k.shape != (6,):
            raise GainError(f"{accepted}; got shape {k.shape}")
        check_vector(
            "translational stiffness",
            k[:3],
            3,
            upper=MAX_TRANSLATIONAL_STIFFNESS,
            unit="N/m",
            scalar_ok=False,
        )
        check_vector(
            "rotational stiffness",
            k[3:],
            3,
            upper=MAX_ROTATIONAL_STIFFNESS,
            unit="N·m/rad",
            scalar_ok=False,
        )
        self._target["stiffness"][:] = k
        self._gains_moving = True

    def set_damping_ratio(self, damping_ratio: float | Sequence[float] | np.ndarray) -> None:
        """Set the target damping ratios ``ζ`` (one number or 6, each >= 0).

        Raises:
            GainError: a wrong shape, or a negative, infinite or NaN ratio.
        """
        self._target["damping_ratio"][:] = check_vector("damping_ratio", damping_ratio, 6)
        self._gains_moving = True

    def set_nullspace(
        self,
        *,
        stiffness: float | Sequence[float] | np.ndarray | None = None,
        configuration: Sequence[float] | np.ndarray | None = None,
        damping_ratio: float | Sequence[float] | np.ndarray | None = None,
    ) -> None:
        """Set nullspace targets; ``None`` leaves one unchanged.

        Args:
            stiffness: ``K_ns`` (N·m/rad), one number or one per joint, >= 0.
            configuration: ``q_ns`` (rad), one per joint.
            damping_ratio: ``ζ_ns``, one number or one per joint, >= 0.

        Raises:
            GainError: a stiffness or damping ratio out of range or of the wrong shape.
            TargetError: a configuration of the wrong shape or not finite.
        """
        n = self._n
        if stiffness is not None:
            self._target["nullspace_stiffness"][:] = check_vector(
                "nullspace_stiffness", stiffness, n, unit="N·m/rad"
            )
            self._gains_moving = True
        if damping_ratio is not None:
            self._target["nullspace_damping_ratio"][:] = check_vector(
                "nullspace_damping_ratio", damping_ratio, n
            )
            self._gains_moving = True
        if configuration is not None:
            self._target["nullspace_configuration"][:] = check_finite(
                "nullspace configuration", configuration, n, unit="rad"
            )

    def set_reference(
        self,
        position: Sequence[float] | np.ndarray,
        quaternion: Sequence[float] | np.ndarray,
        twist: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        """Set the target reference pose (and optionally its twist) of the controlled frame.

        Args:
            position: world position (m).
            quaternion: world orientation (w, x, y, z); normalised here, either sign accepted.
            twist: reference velocity (m/s, then rad/s; world axes), a feed-forward for the
                damping term ``D(ẋ_ref − ẋ)``; ``None`` for zero.

        Raises:
            TargetError: a wrong shape, a non-finite entry, or a zero quaternion.
        """
        p = check_finite("reference position", position, 3, unit="m")
        quat = check_finite("reference quaternion", quaternion, 4, unit="w, x, y, z")
        norm = float(np.linalg.norm(quat))
        if norm < 1e-9:
            raise TargetError(f"reference quaternion must have a non-zero norm, got {quat}")
        v = np.zeros(6) if twist is None else check_finite("reference twist", twist, 6)
        self._target["position"][:] = p
        self._quat_target[:] = quat / norm
        self._quat_moving = True
        self._target["twist"][:] = v

    def set_wrench(self, wrench: Sequence[float] | np.ndarray) -> None:
        """Set the target commanded wrench ``F_cmd`` the TCP exerts on its environment.

        Args:
            wrench: force (N) then torque (N·m), world axes, at the controlled frame's origin.

        Raises:
            TargetError: not 6 finite numbers.
        """
        self._target["wrench"][:] = check_finite("wrench", wrench, 6, unit="N, N·m")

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
            ControlError: the state made the task-space inertia non-finite.
        """
        if not self._initialised:
            self.reset(q, qd)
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
            force += self._modal_damping(inverse_inertia, velocity_error)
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

    def _modal_damping(self, inverse_inertia: np.ndarray, velocity_error: np.ndarray) -> np.ndarray:
        """The damping force ``D (ẋ_ref − ẋ)`` of the ``"inertia"`` design (N, N·m).

        With :math:`A = Λ^{-1} = J M^{-1} J^T` and :math:`B = K^{1/2} A K^{1/2}`,
        :math:`D_1 = 2 K^{1/2} B^{-1/2} K^{1/2}` (the modal design in closed form, no ``Λ``
        needed), so :math:`D = \\mathrm{diag}(\\sqrt{ζ}) D_1 \\mathrm{diag}(\\sqrt{ζ})
        = S B^{-1/2} S` with :math:`S = \\mathrm{diag}(\\sqrt{2ζK})`.
        """
        eigenvalues, vectors, info = lapack.dsyev(inverse_inertia * self._outer)
        if info != 0:
            raise ControlError(f"the damping design failed (info {info}); the state is not finite")
        eigenvalues += REGULARISATION
        modal = vectors.T @ (self._scale * velocity_error)
        modal /= np.sqrt(eigenvalues)
        return self._scale * (vectors @ modal)
