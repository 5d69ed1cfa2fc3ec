"""The safety controller: beside the motion controller, in every physics step of the env.

Like the real iiwa's safety controller it watches the robot (:mod:`hybrid_env.safety.monitors`:
axis range, axis and Cartesian velocity, axis torque, collision detection from the momentum
observer's external-torque estimate) and, once a monitor triggers, stops it with the configured
reaction (:mod:`hybrid_env.safety.stops`: STOP 0 or STOP 1, then hold). Until then it only
observes: the motion controller's torques reach the motors unchanged. Once stopped, the braking
torques replace them, and the robot stays stopped until the episode resets
(:meth:`SafetyController.reset`) or the stop is acknowledged (:meth:`SafetyController.acknowledge`).

The env calls :meth:`SafetyController.command` with the motion controller's torques before every
physics step and :meth:`SafetyController.observe` after it. With ``implementation="compiled"``
(the default) the observer's model terms, its update and the monitors run in one numba kernel per
step (:mod:`hybrid_env.safety.kernel`, no Pinocchio call); ``"numpy"`` is the Pinocchio
reference implementation.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import mujoco
import numpy as np

from hybrid_env.control import ControlLoop
from hybrid_env.control.arm_dynamics import chain_arrays
from hybrid_env.control.errors import check_choice
from hybrid_env.control.impedance import IMPLEMENTATIONS
from hybrid_env.safety.config import SafetyFile
from hybrid_env.safety.kernel import safety_kernel
from hybrid_env.safety.monitors import Monitors
from hybrid_env.safety.observer import MomentumObserver
from hybrid_env.safety.stops import Braking, SafetyStop
from hybrid_env.scene import Scene


@dataclass
class _Watch:
    """What a switched-on safety controller runs: the estimate, the monitors, the braking."""

    observer: MomentumObserver
    monitors: Monitors
    braking: Braking


class SafetyController:
    """The safety controller of a simulated arm (see the module documentation).

    Args:
        scene: the work cell (the arm's actuators, its robot model and limits).
        loop: the control loop, whose joint state readings the safety controller shares.
        config: the safety configuration; ``None`` switches the safety controller off (it then
            passes every torque on and estimates nothing).
        implementation: ``"compiled"`` (one numba kernel per step) or ``"numpy"``.
        estimate_filter: the time constant (s) of the first-order filter on the estimate that
            the fine skills feel contacts with (:attr:`MomentumObserver.filtered_wrench`), for
            a robot whose velocity readings are noisy; None: unfiltered. The monitors always
            read the unfiltered estimate.

    Raises:
        OptionError: another ``implementation``.
        ControllerModelError: ``"compiled"`` with a robot model that is not a serial chain of
            revolute joints.

    Attributes:
        profile: the configuration's profile name (``"off"`` without one).
    """

    def __init__(
        self,
        scene: Scene,
        loop: ControlLoop,
        config: SafetyFile | None,
        implementation: str = "compiled",
        estimate_filter: float | None = None,
    ) -> None:
        robot = scene.robot
        dt = scene.model.opt.timestep
        self._loop = loop
        self._ctrl = np.asarray(scene.arm_actuators)
        self.profile = "off" if config is None else config.profile
        self._watch: _Watch | None = None
        if config is not None:
            self._watch = _Watch(
                MomentumObserver(
                    robot.model,
                    robot.tcp_frame,
                    config.collision.observer_gain,
                    dt,
                    estimate_filter,
                ),
                Monitors(config, robot.limits, dt),
                Braking(robot.model, config.stops, dt),
            )
        self._applied = np.zeros(len(self._ctrl))
        self._commanded = np.zeros(len(self._ctrl))
        self._stop: dict[str, Any] = {}
        self._implementation = check_choice("implementation", implementation, IMPLEMENTATIONS)
        if self._watch is not None and self._implementation == "compiled":
            observer, monitors = self._watch.observer, self._watch.monitors
            observer_arrays, jacobian, mass = observer.kernel_arrays
            monitor_arrays, at_torque = monitors.kernel_arrays
            self._kernel = safety_kernel()
            self._kernel_arrays = (
                *chain_arrays(robot.model, robot.tcp_frame),
                observer_arrays,
                jacobian,
                mass,
                monitor_arrays,
                at_torque,
            )
            self._kernel_scalars = (observer.gain, dt, *monitors.kernel_scalars)

    @property
    def estimate(self) -> MomentumObserver | None:
        """The external-torque estimate: ``estimate.tau_ext`` (N·m, per joint) and
        ``estimate.wrench`` (N, N·m at the TCP, world axes), filtered for the fine skills in
        ``estimate.filtered_wrench``; ``None`` when switched off."""
        return None if self._watch is None else self._watch.observer

    @property
    def stop(self) -> SafetyStop | None:
        """Why the robot is stopped, or None while it runs."""
        return SafetyStop(**self._stop) if self._stop else None

    @property
    def reason(self) -> str | None:
        """The stop's one-line reason (:attr:`SafetyStop.reason`), or None while it runs."""
        stop = self.stop
        return None if stop is None else stop.reason

    def reset(self, data: mujoco.MjData) -> None:
        """Start an episode at the arm's state in ``data``: no stop, a zero estimate."""
        self._stop.clear()
        if self._watch is not None:
            q, qd = self._loop.state(data)
            self._watch.observer.reset(q, qd)
            self._watch.monitors.reset(qd)

    def acknowledge(self, data: mujoco.MjData) -> None:
        """Release a stop (the operator's acknowledgement) at the arm's state in ``data``.

        The motion controller takes over again at once: reset its reference to where the arm
        stands first (e.g. :meth:`hybrid_env.options.robot.SimulatedRobot.hold_here`).
        """
        self.reset(data)

    @property
    def kernel_arguments(self) -> tuple[bool, tuple[object, ...] | None] | None:
        """For a kernel that runs the safety cycles itself (:mod:`hybrid_env.envs.
        substep_kernel`): whether the controller watches and its arrays (its own, not copies:
        the arguments of :func:`~hybrid_env.safety.kernel.safety_cycle` from ``links`` to
        ``scalars``; None when switched off). None where a kernel cannot do all of a cycle:
        the ``"numpy"`` implementation, a stopped robot (the braking), a TCP force threshold
        (a least-squares solve), a filtered estimate (``estimate_filter``). Hand the result to
        :meth:`take_kernel_result`."""
        if self._watch is None:
            return False, None
        if (
            self._implementation != "compiled"
            or self._stop
            or self._watch.monitors.tcp_force is not None
            or self._watch.observer.filtered
        ):
            return None
        return True, (*self._kernel_arrays, self._kernel_scalars)

    def take_kernel_result(
        self,
        data: mujoco.MjData,
        tau: np.ndarray,
        code: int,
        joint: int,
        value: float,
        limit: float,
    ) -> None:
        """After a kernel ran running cycles (:attr:`kernel_arguments`): ``tau`` (N·m) was
        commanded and applied at the last; a monitor's ``code``, ``joint``, ``value`` and
        ``limit`` there (:func:`~hybrid_env.safety.kernel.safety_cycle`; code 0 for none)
        start its stop at the state in ``data``."""
        self._commanded = self._applied = tau
        watch = self._watch
        if watch is None or not code:
            return
        stop = watch.monitors.stop_from_kernel(
            code, joint, value, limit, watch.observer, float(data.time)
        )
        self._start_stop(stop, *self._loop.current(data))

    def _start_stop(self, stop: SafetyStop | None, q: np.ndarray, qd: np.ndarray) -> None:
        """Record ``stop`` (if any) and start its braking at the state ``q``, ``qd``."""
        if stop is not None and self._watch is not None:
            self._stop.update(asdict(stop))
            self._watch.braking.start(stop.reaction, q, qd, self._applied)

    def command(self, data: mujoco.MjData, tau: np.ndarray) -> np.ndarray:
        """The torques (N·m) for this physics step: the motion controller's ``tau`` (already in
        ``data.ctrl``) while running; once stopped, the braking torques, written to
        ``data.ctrl`` in their place. :meth:`observe` reads ``tau`` (a float64 vector), which
        must stay unchanged until then."""
        self._commanded = tau
        if self._watch is None or not self._stop:
            self._applied = tau
            return tau
        q, qd = self._loop.state(data)
        self._applied = self._watch.braking.torque(q, qd)
        data.ctrl[self._ctrl] = self._applied
        return self._applied

    def observe(self, data: mujoco.MjData) -> None:
        """After a physics step: update the estimate and, while running, check the monitors;
        a monitor that triggers starts its stop reaction."""
        watch = self._watch
        if watch is None:
            return
        if self._implementation == "compiled":
            q, qd = self._loop.current(data)
            code, joint, value, limit = self._kernel(
                q,
                qd,
                self._applied,
                self._commanded,
                *self._kernel_arrays,
                self._kernel_scalars,
                not self._stop,
            )
            watch.observer.filter()
            if self._stop:
                return
            stop = watch.monitors.stop_from_kernel(
                code, joint, value, limit, watch.observer, float(data.time)
            )
        else:
            q, qd = self._loop.state(data)
            watch.observer.update(q, qd, self._applied)
            watch.observer.filter()
            if self._stop:
                return
            stop = watch.monitors.check(q, qd, self._commanded, watch.observer, float(data.time))
        self._start_stop(stop, q, qd)
