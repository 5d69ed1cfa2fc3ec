"""The compiled implementation of the Cartesian impedance controller: its kernel and arrays.

:class:`CompiledCartesianLaw` is the part of
:class:`~hybrid_env.control.CartesianImpedanceController` that runs the law as one call of the
numba kernel of :mod:`hybrid_env.control.cartesian_kernel` per cycle, on the controller's own
arrays (filters, derived gains, the torque limiter's last torque), and that hands those arrays
to a kernel that runs cycles itself (:attr:`CompiledCartesianLaw.kernel_arguments`, the
env's compiled loop over physics steps, :mod:`hybrid_env.envs.substep_kernel`).

Units: rad, rad/s, N·m.
"""

from __future__ import annotations

import numba
import numpy as np

from hybrid_env.control.cartesian_kernel import (
    DAMPING_INERTIA,
    DAMPING_UNIT,
    PROJECTOR_DYNAMIC,
    PROJECTOR_KINEMATIC,
    STATUS_GAINS_SETTLED,
    STATUS_QUAT_SETTLED,
    cartesian_kernel,
    check_status,
)
from hybrid_env.control.damping import REGULARISATION
from hybrid_env.control.filters import FirstOrderFilter, TorqueLimiter


class CompiledCartesianLaw:
    """What the Cartesian impedance controller adds for ``implementation="compiled"``."""

    _n: int
    _initialised: bool
    _implementation: str
    _damping: str
    _projector: str
    _gains: FirstOrderFilter
    _targets: FirstOrderFilter
    _gains_moving: bool
    _quat_moving: bool
    _quat: np.ndarray
    _quat_target: np.ndarray
    _outer: np.ndarray
    _scale: np.ndarray
    _unit_damping: np.ndarray
    _ns_damping: np.ndarray
    _max_wrench: np.ndarray
    _limit_wrench: bool
    _limiter: TorqueLimiter
    _error: np.ndarray
    _kernel: numba.core.registry.CPUDispatcher
    _kernel_arrays: tuple[object, ...]
    _kernel_flags: tuple[object, ...]

    def _bind_kernel(self, chain: tuple[np.ndarray, np.ndarray], reference: float) -> None:
        """Load the kernel and gather its arrays: the model's ``chain``
        (:func:`~hybrid_env.control.arm_dynamics.chain_arrays`) and the controller's own;
        ``reference`` is the reference's per-cycle filter factor."""
        self._kernel = cartesian_kernel()
        self._kernel_arrays = (
            *chain,
            *self._gains.kernel_arrays,
            *self._targets.kernel_arrays,
            self._quat,
            self._quat_target,
            (self._outer, self._scale, self._unit_damping, self._ns_damping),
            self._max_wrench,
            self._limiter.kernel_arrays,
            self._error,
        )
        self._kernel_flags = (
            self._limit_wrench,
            DAMPING_INERTIA if self._damping == "inertia" else DAMPING_UNIT,
            PROJECTOR_DYNAMIC if self._projector == "dynamic" else PROJECTOR_KINEMATIC,
            float(reference),
            REGULARISATION,
        )

    @property
    def kernel_arguments(self) -> tuple[tuple[object, ...], tuple[object, ...]] | None:
        """For a kernel that runs control cycles itself (:mod:`hybrid_env.envs.substep_kernel`):
        the compiled law's arrays (the controller's own, not copies: the arguments of
        :func:`~hybrid_env.control.cartesian_kernel.cartesian_cycle` from ``links`` to
        ``error``) and its options now; None for ``"numpy"`` or before the first reset. Hand
        the cycles' status bits to :meth:`take_status`."""
        if self._implementation != "compiled" or not self._initialised:
            return None
        return self._kernel_arrays, (self._gains_moving, self._quat_moving, *self._kernel_flags)

    def take_status(self, status: int, q: np.ndarray, qd: np.ndarray) -> None:
        """Take the status bits of compiled cycles (``STATUS_*`` of
        :mod:`hybrid_env.control.cartesian_kernel`): settled gains or orientation stop moving.

        Raises:
            ControlError: a failure bit, at the state ``q`` (rad), ``qd`` (rad/s).
        """
        if status:
            check_status(status, q, qd)
            self._gains_moving &= not status & STATUS_GAINS_SETTLED
            self._quat_moving &= not status & STATUS_QUAT_SETTLED

    def take_flags(self, gains_moving: bool, quat_moving: bool) -> None:
        """Take whether the gains and the reference orientation still move after compiled
        cycles that set the reference themselves (:mod:`hybrid_env.envs.stream_kernel`)."""
        self._gains_moving, self._quat_moving = gains_moving, quat_moving

    def _compute_compiled(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """One control cycle in one call of the compiled kernel, model terms included; the
        torque (N·m), a new array."""
        tau = np.empty(self._n)
        flags = (self._gains_moving, self._quat_moving, *self._kernel_flags)
        self.take_status(self._kernel(q, qd, *self._kernel_arrays, tau, flags), q, qd)
        return tau
