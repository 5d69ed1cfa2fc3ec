"""What every torque controller of the arm shares: its model, its torque limiter, and the
checks of the model, the torque limits and the joint state it is given."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from hybrid_env.control.errors import (
    ControllerModelError,
    JointStateError,
    check_finite,
    check_vector,
)
from hybrid_env.control.filters import TorqueLimiter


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


class LimitedTorqueController:
    """Base of the controllers: the Pinocchio model they compute on and the
    :class:`~hybrid_env.control.filters.TorqueLimiter` their torques pass through.

    Subclasses set ``_model`` and ``_limiter`` in their constructors.
    """

    _model: pin.Model
    _limiter: TorqueLimiter

    @property
    def model(self) -> pin.Model:
        """The controller's Pinocchio model."""
        return self._model

    @property
    def torque_limit(self) -> np.ndarray:
        """Torque saturation per joint (N·m)."""
        return self._limiter.torque_limit

    @property
    def delta_tau_max(self) -> np.ndarray:
        """Rate limit per joint (N·m per cycle)."""
        return self._limiter.delta_tau_max

    @property
    def last_torque(self) -> np.ndarray:
        """The torque commanded at the last cycle (N·m)."""
        return self._limiter.last
