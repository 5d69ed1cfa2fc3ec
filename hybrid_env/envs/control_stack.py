"""What drives the low-level env's arm: the reference guard, the Cartesian impedance controller,
the control loop of the simulated robot and the safety controller beside it.

:func:`control_stack` builds them from the env's arguments in the order they depend on each
other: the guard's wrench bound is the controller's ``max_wrench``; the loop binds the controller
to the simulated robot (ideal or realistic); the safety controller watches the loop.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from hybrid_env.control import CartesianImpedanceController, ControlLoop, FilterFactors
from hybrid_env.control.guard import GuardLimits, ReferenceGuard
from hybrid_env.control.impedance import IMPLEMENTATIONS
from hybrid_env.envs.arguments import EnvSpecError, safety_config
from hybrid_env.envs.reference import guard_limits
from hybrid_env.robot_model import RobotModel, control_loop
from hybrid_env.safety import SafetyController
from hybrid_env.scene import Scene

NULLSPACE_FILTER = 0.1
"""Per-cycle filter factor of the controller's nullspace target (a 10 ms time constant): the
target follows streamed joint paths (the reach option), so it is filtered as fast as the
reference rather than at the controller's cautious default."""


class ControlStack(NamedTuple):
    """The env's guard, controller, loop and safety controller (in that order)."""

    guard: ReferenceGuard
    controller: CartesianImpedanceController
    loop: ControlLoop
    safety: SafetyController


def control_stack(
    scene: Scene,
    stiffness: np.ndarray,
    reference_guard: GuardLimits | dict[str, Any] | None,
    robot_model: RobotModel,
    safety: str | Path,
    implementation: str = "compiled",
) -> ControlStack:
    """Build the control stack of a low-level env.

    Args:
        scene: the work cell.
        stiffness: (6,) the controller's start stiffness (N/m, then N·m/rad; TCP axes).
        reference_guard: the env argument ``reference_guard`` (limits, their fields or None).
        robot_model: the simulated robot (ideal or realistic).
        safety: the env argument ``safety`` (a profile name, ``"off"`` or a YAML path).
        implementation: the env argument ``controller_implementation``: ``"compiled"`` (the
            control law and the safety controller's monitoring each in one numba kernel per
            physics step) or ``"numpy"`` (the reference implementations; same torques to
            1e-9 N·m).

    Raises:
        EnvSpecError: invalid guard limits, safety configuration or implementation.
    """
    if implementation not in IMPLEMENTATIONS:
        raise EnvSpecError(
            f"unknown controller_implementation {implementation!r}; accepted: "
            f"{', '.join(IMPLEMENTATIONS)}"
        )
    guard = ReferenceGuard(guard_limits(reference_guard))
    controller = CartesianImpedanceController(
        scene.robot.model,
        scene.robot.tcp_frame,
        stiffness=stiffness,
        filters=FilterFactors(nullspace=NULLSPACE_FILTER),
        max_wrench=guard.limits.max_wrench,
        implementation=implementation,  # type: ignore[arg-type]  (checked above)
    )
    loop = control_loop(scene, controller, robot_model)
    return ControlStack(
        guard,
        controller,
        loop,
        SafetyController(
            scene, loop, safety_config(safety), implementation, robot_model.estimate_filter
        ),
    )
