"""Payloads: a rigid extra body fixed to a frame of the controller's or the simulator's model.

Either side can carry a payload the other does not know, which is how the controller's robustness
to model error is measured: :func:`with_payload` gives the controller's Pinocchio model a payload,
:func:`add_mujoco_payload` gives the simulated robot one.

A payload is a mass ``m`` (kg) with its centre of mass ``c`` given in the frame it is fixed to
(m) and an optional rotational inertia ``I_c`` about that centre, in the same frame (kg·m²; a point
mass by default). Combining it with a body of mass ``m_1``, centre ``c_1`` and inertia ``I_1``
gives the mass ``m_1 + m``, the centre ``c' = (m_1 c_1 + m c) / (m_1 + m)`` and, by the parallel
axis theorem, ``I' = Σ_i I_i + m_i (|d_i|² 1 − d_i d_iᵀ)`` with ``d_i = c_i − c'``.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
import pinocchio as pin

from hybrid_env.control.errors import ControllerModelError, check_finite, check_scalar


def _payload_arguments(
    mass: float, com: Sequence[float] | np.ndarray, inertia: np.ndarray | None
) -> tuple[float, np.ndarray, np.ndarray]:
    mass = check_scalar("payload mass", mass, unit="kg", error=ControllerModelError)
    com = check_finite("payload centre of mass", com, 3, unit="m", error=ControllerModelError)
    if inertia is None:
        return mass, com, np.zeros((3, 3))
    rot = np.array(inertia, dtype=float)
    if (
        rot.shape != (3, 3)
        or not np.all(np.isfinite(rot))
        or not np.allclose(rot, rot.T)
        or np.linalg.eigvalsh(rot)[0] < 0.0
    ):
        raise ControllerModelError(
            "payload inertia must be a finite, symmetric, positive semi-definite 3x3 matrix "
            f"(kg·m², about the centre of mass), got {inertia!r}"
        )
    return mass, com, rot


def with_payload(
    model: pin.Model,
    mass: float,
    com_in_frame: Sequence[float] | np.ndarray,
    frame_id: int,
    inertia: np.ndarray | None = None,
) -> pin.Model:
    """A copy of a Pinocchio model with a rigid payload fixed to one of its frames.

    Args:
        model: the model (left unchanged).
        mass: payload mass (kg), >= 0.
        com_in_frame: payload centre of mass in the frame ``frame_id`` (m).
        frame_id: the frame the payload is fixed to (e.g. the TCP frame).
        inertia: rotational inertia about the centre of mass, in the frame ``frame_id``
            (kg·m²); ``None`` for a point mass.

    Returns:
        The modified copy: the payload is added to the inertia of the frame's parent joint.

    Raises:
        ControllerModelError: a negative mass, a non-finite centre, an invalid inertia, an
            unknown frame, or a frame fixed to the universe (a payload there moves nothing).
    """
    mass, com, rot = _payload_arguments(mass, com_in_frame, inertia)
    if not 0 <= frame_id < model.nframes:
        raise ControllerModelError(
            f"frame_id must be in [0, {model.nframes - 1}] (the model's frames), got {frame_id}"
        )
    frame = model.frames[frame_id]
    if frame.parentJoint == 0:
        raise ControllerModelError(
            f"frame {frame.name!r} is fixed to the universe; a payload there moves no joint"
        )
    copy = pin.Model(model)
    placement = frame.placement
    joint_rotation = placement.rotation
    payload = pin.Inertia(mass, placement.act(com), joint_rotation @ rot @ joint_rotation.T)
    copy.inertias[frame.parentJoint] = copy.inertias[frame.parentJoint] + payload
    return copy


def add_mujoco_payload(
    model: mujoco.MjModel,
    body: int,
    mass: float,
    com_in_body: Sequence[float] | np.ndarray,
    inertia: np.ndarray | None = None,
) -> None:
    """Fix a rigid payload to a body of a compiled MuJoCo model, in place.

    The body's mass, centre of mass (``body_ipos``) and principal inertia (``body_inertia``,
    ``body_iquat``) are replaced by those of the body and payload together, then the model's
    derived constants are recomputed (:func:`mujoco.mj_setConst`).

    Args:
        model: the compiled model, modified in place.
        body: the body id.
        mass: payload mass (kg), >= 0.
        com_in_body: payload centre of mass in the body frame (m).
        inertia: rotational inertia about the payload's centre, in the body frame (kg·m²);
            ``None`` for a point mass.

    Raises:
        ControllerModelError: an invalid payload or body id.
    """
    mass, com, rot = _payload_arguments(mass, com_in_body, inertia)
    if not 0 < body < model.nbody:
        raise ControllerModelError(f"body must be in [1, {model.nbody - 1}], got {body}")
    body_mass = float(model.body_mass[body])
    body_com = model.body_ipos[body].copy()
    frame = np.empty(9)
    mujoco.mju_quat2Mat(frame, model.body_iquat[body])
    frame = frame.reshape(3, 3)
    total = body_mass + mass
    centre = (body_mass * body_com + mass * com) / total
    tensor = frame @ np.diag(model.body_inertia[body]) @ frame.T + rot
    for m_i, c_i in ((body_mass, body_com), (mass, com)):
        d = c_i - centre
        tensor += m_i * (d @ d * np.eye(3) - np.outer(d, d))
    principal, axes = np.linalg.eigh(tensor)
    if np.linalg.det(axes) < 0.0:
        axes[:, 0] = -axes[:, 0]
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, axes.ravel())
    model.body_mass[body] = total
    model.body_ipos[body] = centre
    model.body_inertia[body] = principal
    model.body_iquat[body] = quat
    mujoco.mj_setConst(model, mujoco.MjData(model))
