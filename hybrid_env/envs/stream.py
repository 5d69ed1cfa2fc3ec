"""The low-level env's physics steps along a sampled reference, in one compiled call.

:class:`StreamRunner` runs :func:`~hybrid_env.envs.stream_kernel.run_stream` where the env's
compiled loop applies (:meth:`~hybrid_env.envs.substeps.SubstepRunner.compiled_inputs`) and
hands its results back to the monitor, the safety controller, the Cartesian controller and the
reference guard, so that every object is where the step-by-step calls (``set_reference``,
``set_nullspace``, ``physics_step`` per sample) would have left it.

Units: m, rad, s; quaternions (w, x, y, z); world frame.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

import mujoco
import numpy as np

from hybrid_env.control import CartesianImpedanceController
from hybrid_env.control.errors import TargetError
from hybrid_env.control.guard import ReferenceGuard
from hybrid_env.control.kernel_cache import entry_point
from hybrid_env.control.reference_stream import ReferenceStream
from hybrid_env.envs.native_mujoco import NativeMujocoError
from hybrid_env.envs.stream_kernel import stream_kernel
from hybrid_env.envs.substeps import SubstepRunner
from hybrid_env.scene import Scene

_Result = tuple[int, int, int, int, bool, bool, bool, bool, int, int, float, float]


class StreamRunner:
    """Runs the physics steps that follow a :class:`ReferenceStream` (module documentation).

    Args:
        substeps: the env's physics-step runner.
        controller: the env's Cartesian impedance controller.
        scene: the env's work cell (its model and TCP site).
        data: the env's data.
    """

    def __init__(
        self,
        substeps: SubstepRunner,
        controller: CartesianImpedanceController,
        scene: Scene,
        data: mujoco.MjData,
    ) -> None:
        self._substeps, self._controller, self._data = substeps, controller, data
        self._tcp = (data.site_xpos[scene.tcp_site], data.site_xmat[scene.tcp_site])
        """Views of the TCP site's rows (``MjData``'s buffers stay where they are)."""
        self._timestep = float(scene.model.opt.timestep)
        self._call: Callable[..., _Result] | None = None
        """The kernel: loaded at the first stream (an env that follows none never loads it),
        called through numba's dispatcher once, then through its machine code."""
        self._entry: Callable[..., _Result] | None = None
        self._available = substeps.compiled

    def _kernel(self) -> Callable[..., _Result] | None:
        """The kernel's callable now, loaded (or compiled) at the first call; None without
        libmujoco (with a warning, once)."""
        if self._call is None and self._available:
            try:
                self._call = stream_kernel()
                self._entry = entry_point(self._call)
            except NativeMujocoError as error:
                self._available = False
                warnings.warn(
                    f"{error}; reference streams run one step at a time",
                    RuntimeWarning,
                    stacklevel=2,
                )
        return self._call

    def follow(
        self,
        stream: ReferenceStream,
        first: int,
        record: tuple[np.ndarray, np.ndarray],
        guard: ReferenceGuard,
    ) -> int:
        """Up to ``len(record[0])`` physics steps, step ``j`` following sample ``first + j``
        of ``stream`` through ``guard`` (:meth:`hybrid_env.envs.assembly.IiwaBlockAssemblyEnv.
        follow_reference`); ``record`` gets the arm's joint positions and velocities after
        each step (rows, rad and rad/s).

        Returns:
            The steps run: 0 where the compiled loop does not apply or the guard would hold
            the first sample back; fewer than asked before a sample the guard would hold back
            or that is not a finite pose, and after a step at which a safety monitor triggered
            or the simulation became unstable.

        Raises:
            ControlError: the control law failed (as
                :meth:`~hybrid_env.control.CartesianImpedanceController.compute`).
        """
        self._check(stream, first, record)
        compiled = self._substeps.compiled_inputs() if len(record[0]) else None
        kernel = None if compiled is None else self._kernel()
        if compiled is None or kernel is None:
            return 0
        inputs, tau = compiled
        lead = np.empty(6)
        time = float(self._data.time)
        result = kernel(
            len(record[0]),
            first,
            stream.arrays,
            guard.kernel_limits,
            self._tcp,
            (*record, lead),
            inputs,
        )
        self._call = self._entry
        done, _, _, failure, gains_moving, quat_moving, saturated, unstable = result[:8]
        self._substeps.take_results(done, tau, saturated, unstable, result[8:])
        passed = done + (failure != 0)  # a failed law's step had its reference set
        if passed:
            for _ in range(passed - 1):  # MuJoCo adds the timestep once a step: the same sum
                time += self._timestep
            stiffness = tuple(self._controller.target("stiffness").tolist())
            x, y, z, rx, ry, rz = lead.tolist()
            guard.passed((x, y, z), (rx, ry, rz), stiffness, time)
            self._controller.take_flags(gains_moving, quat_moving)
        sensed = self._substeps.sensed
        self._controller.take_status(failure, sensed.q, sensed.qd)
        return done

    def _check(
        self, stream: ReferenceStream, first: int, record: tuple[np.ndarray, np.ndarray]
    ) -> None:
        """Refuse samples or records that the kernel would read or write out of bounds.

        Raises:
            TargetError: a ``first`` sample that is not an integer, or that leaves the stream
                with the record's length; a stream of another joint count; records that are
                not two C-contiguous float64 arrays of one row per step and one per joint.
        """
        n = len(self._substeps.sensed.q)
        count = len(record[0])
        if not isinstance(first, int | np.integer) or isinstance(first, bool):
            raise TargetError(f"the first sample must be an integer index, got {first!r}")
        if not 0 <= first <= len(stream) - count:
            raise TargetError(
                f"samples {first} to {first + count - 1} are not all in the stream of "
                f"{len(stream)} samples"
            )
        if stream.nullspace.shape[1] != n:
            raise TargetError(
                f"the stream's nullspace configurations have {stream.nullspace.shape[1]} "
                f"joints, the arm {n}"
            )
        for name, array in zip(("positions", "velocities"), record, strict=True):
            if (
                not isinstance(array, np.ndarray)
                or array.dtype != np.float64
                or array.shape != (count, n)
                or not array.flags.c_contiguous
            ):
                raise TargetError(
                    f"the recorded joint {name} must be a C-contiguous float64 array of "
                    f"shape ({count}, {n}), one row per step"
                )
