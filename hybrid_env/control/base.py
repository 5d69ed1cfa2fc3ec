"""What every torque controller of the arm shares: its model and its torque limiter."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from hybrid_env.control.filters import TorqueLimiter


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
