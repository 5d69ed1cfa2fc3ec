"""The physics steps of a low-level env step: in one compiled call where that is exact.

:class:`SubstepRunner` runs an env step's ``n_substeps`` physics steps. Where the compiled loop
(:mod:`hybrid_env.envs.substep_kernel`) does exactly what the env's per-step hooks would do, it
runs them in one call; otherwise, and for what is left after the loop stopped early (a safety
stop: the braking runs in Python), it calls the env's ``physics_step`` once per step. A skill
that drives the reference at 1 kHz steps the physics one step at a time (``physics_step``,
:meth:`SubstepRunner.step`): one compiled call per step where the loop applies. The loop
applies to the default low-level env: the compiled Cartesian controller driving the arm through
exact joint sensors without latency (an ideal robot), the compiled safety controller running
(or switched off) without a TCP force threshold, no camera perception, and none of the hooks
(the env's ``before_substep``, ``after_substep``, ``physics_step``; the loop's ``apply``, the
controller's ``compute``, the safety controller's ``command`` and ``observe``, the monitor's
``check_torque`` and ``after_substep``, the observer's ``after_substep``) replaced on the
instance or overridden by a subclass. Everything else steps one hook at a time, as before:
a realistic robot, a camera, a skill's own controller in the loop, a stopped robot, an
unstable simulation.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

import mujoco
import numpy as np

from hybrid_env.control import CartesianImpedanceController, ControlLoop
from hybrid_env.control.kernel_cache import entry_point
from hybrid_env.control.rigid_body import FRAME_SIZE, LINK_COLUMNS
from hybrid_env.control.sensors import SensedState
from hybrid_env.envs.monitor import SimulationMonitor
from hybrid_env.envs.native_mujoco import NativeMujocoError, data_layout
from hybrid_env.envs.observation import Observer
from hybrid_env.envs.substep_kernel import substep_kernel
from hybrid_env.safety import SafetyController

_Arguments = tuple[
    tuple[tuple[object, ...], tuple[object, ...]],
    tuple[np.ndarray, np.ndarray, np.ndarray],
    tuple[bool, tuple[object, ...] | None],
]
"""The controller's, the loop's and the safety controller's kernel arguments."""

ENV_HOOKS: tuple[str, ...] = ("before_substep", "after_substep", "physics_step")
"""The env's hooks that the compiled loop reproduces."""


def _class_methods(obj: object, cls: type, names: tuple[str, ...]) -> bool:
    """Whether ``obj``'s class runs ``cls``'s own methods ``names`` (none overridden)."""
    return all(getattr(type(obj), name) is getattr(cls, name) for name in names)


class SubstepRunner:
    """Runs the physics steps of an env step (see the module documentation).

    Args:
        model: the env's model.
        data: the env's data.
        loop: the control loop (its controller must be ``controller`` for the compiled loop).
        controller: the env's Cartesian impedance controller.
        safety: the safety controller.
        monitor: the simulation monitor.
        observer: the env's observer (the compiled loop needs one without a camera).
        env: the env and the class whose :data:`ENV_HOOKS` the compiled loop reproduces.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        loop: ControlLoop,
        controller: CartesianImpedanceController,
        safety: SafetyController,
        monitor: SimulationMonitor,
        observer: Observer,
        env: tuple[object, type],
    ) -> None:
        self._model, self._data = model, data
        self._loop, self._controller, self._safety = loop, controller, safety
        self._monitor, self._observer = monitor, observer
        self._env = env[0]
        self._hooks_only = False
        hooks: tuple[tuple[object, type, tuple[str, ...]], ...] = (
            (*env, ENV_HOOKS),
            (loop, ControlLoop, ("apply",)),
            (controller, CartesianImpedanceController, ("compute",)),
            (safety, SafetyController, ("command", "observe")),
            (monitor, SimulationMonitor, ("check_torque", "after_substep")),
            (observer, Observer, ("after_substep",)),
        )
        self._classes_own = all(_class_methods(*hook) for hook in hooks)
        """Whether no class overrides a hook (classes do not change)."""
        self._hook_names = tuple(name for _, _, names in hooks for name in names)
        """Every hook's name: the env's, loop's, controller's, safety's, monitor's, observer's."""
        self._hook_owners: tuple[dict[str, object], ...] = tuple(
            vars(obj) for obj, _, names in hooks for _ in names
        )
        """The live attribute dict of each hook's object (a hook replaced on an instance shows
        there), in the order of :attr:`_hook_names`."""
        self._kernel = None
        self._call: Callable[..., tuple[int, int, int, bool, bool, int, int, float, float]]
        """The kernel's first call goes through numba's dispatcher, which checks the arguments'
        types against its signature; the later calls, with arguments of the same types, call
        its machine code directly (:func:`~hybrid_env.control.kernel_cache.entry_point`)."""
        self._layout = np.zeros(0, dtype=np.int64)
        if controller.implementation == "compiled":
            try:
                self._layout = data_layout().as_array()
                self._kernel = substep_kernel()
                self._call = self._kernel
                self._entry = entry_point(self._kernel)
            except NativeMujocoError as error:
                warnings.warn(
                    f"{error}; the env runs its physics steps one hook at a time",
                    RuntimeWarning,
                    stacklevel=2,
                )
        n = len(controller.last_torque)
        vector = np.zeros(n)
        self._off = (
            np.zeros((n, LINK_COLUMNS)),
            np.zeros(FRAME_SIZE),
            (vector,) * 5,
            np.zeros((6, n)),
            np.zeros((n, n)),
            (vector,) * 6,
            vector,
            (0.0,) * 6,
        )
        """Arrays of the kernel's types for a safety controller switched off (never read)."""
        self._shared: bool | None = None
        self._native = (model._address, data._address, self._layout)
        self._data_arrays = (data.qpos, data.qvel, data.ctrl, data.qfrc_actuator, data.qfrc_damper)
        """Views of ``data``'s arrays (its buffers stay where they are for its lifetime)."""

    @property
    def compiled(self) -> bool:
        """Whether the compiled loop is available (it still applies only where exact)."""
        return self._kernel is not None

    @property
    def sensed(self) -> SensedState:
        """The control loop's joint readings (as the last physics step read them)."""
        return self._loop.sensed

    def run(self, n_substeps: int, physics_step: Callable[[], None]) -> None:
        """Run ``n_substeps`` physics steps, stopping after one at which the simulation became
        unstable; where the compiled loop does not apply, or for the steps after it stopped,
        ``physics_step`` (the env's, which calls :meth:`step`) runs each, with the hooks."""
        arguments = self._arguments()
        done = 0 if arguments is None else self._run_compiled(n_substeps, arguments)
        if done and self._monitor.unstable:
            return
        self._hooks_only = True
        try:
            for _ in range(n_substeps - done):
                physics_step()
                if self._monitor.unstable:
                    break
        finally:
            self._hooks_only = False

    def step(self) -> None:
        """One physics step: the compiled loop's where it applies, else the env's hooks
        (``before_substep``, ``mj_step``, ``after_substep``); within :meth:`run`'s steps after
        the loop, always the hooks (the loop was found not to apply)."""
        if not self._hooks_only:
            arguments = self._arguments()
            if arguments is not None:
                self._run_compiled(1, arguments)
                return
        env = self._env
        env.before_substep()  # type: ignore[attr-defined]  (the env's hooks)
        mujoco.mj_step(self._model, self._data)
        env.after_substep()  # type: ignore[attr-defined]

    def _applies(self) -> bool:
        """Whether the compiled loop does exactly what the hooks would do now."""
        return self._arguments() is not None

    def _arguments(self) -> _Arguments | None:
        """The controller's, the loop's and the safety controller's kernel arguments where the
        compiled loop does exactly what the hooks would do now, else None."""
        if (
            self._kernel is None
            or self._monitor.unstable
            or self._observer.camera is not None
            or self._loop.controller is not self._controller
            or not self._classes_own
            or self._hook_replaced()
        ):
            return None
        controller = self._controller.kernel_arguments
        addresses = self._loop.kernel_addresses
        watch = self._safety.kernel_arguments
        if controller is None or addresses is None or watch is None:
            return None
        return controller, addresses, watch

    def _hook_replaced(self) -> bool:
        """Whether an instance replaced one of its hooks (a look-up per hook: the objects'
        attribute dicts are far longer than their hook lists)."""
        return any(map(dict.__contains__, self._hook_owners, self._hook_names))

    def _share(self, controller: tuple[object, ...], safety: tuple[object, ...]) -> bool:
        """Whether the controller's model is the safety controller's (equal chain arrays), so
        the observer's terms after a step are the law's before the next (checked once)."""
        if self._shared is None:
            self._shared = all(
                np.array_equal(mine, theirs)  # type: ignore[arg-type]  (arrays)
                for mine, theirs in zip(controller[:2], safety[:2], strict=True)
            )
        return self._shared

    def _run_compiled(self, n_substeps: int, arguments: _Arguments) -> int:
        """The compiled loop over up to ``n_substeps`` steps with :meth:`_arguments`'
        ``arguments``; returns the steps it ran.

        Raises:
            ControlError: the control law failed (as :meth:`CartesianImpedanceController.compute`).
        """
        inputs, tau = self._physics_inputs(arguments)
        done, settled, failure, saturated, unstable, code, joint, value, limit = self._call(
            n_substeps, *inputs
        )
        self._call = self._entry
        self.take_results(done, tau, saturated, unstable, (code, joint, value, limit))
        sensed = self._loop.sensed
        self._controller.take_status(settled, sensed.q, sensed.qd)
        self._controller.take_status(failure, sensed.q, sensed.qd)
        return done

    def compiled_inputs(self) -> tuple[tuple[object, ...], np.ndarray] | None:
        """For a kernel that runs physics steps with
        :func:`~hybrid_env.envs.substep_kernel.run_substeps`: its arguments after
        ``n_substeps`` and the torque array they write, where the compiled loop does exactly
        what the hooks would do now (else None). Hand the results to :meth:`take_results`."""
        if self._hooks_only:
            return None
        arguments = self._arguments()
        return None if arguments is None else self._physics_inputs(arguments)

    def _physics_inputs(self, arguments: _Arguments) -> tuple[tuple[object, ...], np.ndarray]:
        """The arguments of :func:`~hybrid_env.envs.substep_kernel.run_substeps` after
        ``n_substeps`` for :meth:`_arguments`' ``arguments``, and the torque array they
        write."""
        controller, addresses, (watching, safety_arrays) = arguments
        shared = safety_arrays is not None and self._share(controller[0], safety_arrays)
        sensed = self._loop.sensed
        counters, monitor_arrays = self._monitor.kernel_arguments
        tau = np.empty(len(sensed.q))
        inputs = (
            self._native,
            (*self._data_arrays, counters),
            addresses,
            (sensed.q, sensed.qd, sensed.torque),
            controller,
            tau,
            (watching, shared, safety_arrays or self._off),
            monitor_arrays,
            self._monitor.saturated,
        )
        return inputs, tau

    def take_results(
        self,
        done: int,
        tau: np.ndarray,
        saturated: bool,
        unstable: bool,
        stop: tuple[int, int, float, float],
    ) -> None:
        """Hand a compiled run's results to the monitor and the safety controller: ``done``
        steps, the last torque ``tau``, the saturation and instability, the safety monitor's
        code, joint, value and limit."""
        self._monitor.saturated = saturated
        self._monitor.unstable = unstable
        if done:
            self._safety.take_kernel_result(self._data, tau, *stop)
