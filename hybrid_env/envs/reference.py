"""The low-level env's reference input: every skill and every RL action sets the impedance
reference through the env's :class:`~hybrid_env.control.guard.ReferenceGuard`.

Frames and units: world frame; metres, radians, seconds; quaternions (w, x, y, z).
"""

from __future__ import annotations

import mujoco
import numpy as np
from gymnasium import spaces

from hybrid_env.control import CartesianImpedanceController
from hybrid_env.control.guard import GuardedReference, GuardLimits, ReferenceGuard
from hybrid_env.control.reference_stream import ReferenceStream
from hybrid_env.envs.actions import (
    checked_action,
    commanded_impedance,
    gripper_command,
    stepped_reference,
)
from hybrid_env.envs.arguments import EnvSpecError
from hybrid_env.envs.stream import StreamRunner
from hybrid_env.fine import tcp_pose
from hybrid_env.scene import Scene
from skills.schema import validate


def guard_limits(reference_guard: GuardLimits | dict[str, object] | None) -> GuardLimits:
    """The env argument ``reference_guard`` as limits (``None``: the defaults).

    Raises:
        EnvSpecError: a mapping with an unknown field or a value out of range.
    """
    if reference_guard is None or isinstance(reference_guard, GuardLimits):
        return reference_guard or GuardLimits()
    return validate(GuardLimits, reference_guard, "reference_guard", EnvSpecError)


class GuardedReferenceInput:
    """What the low-level env adds to set its controller's reference through its guard."""

    scene: Scene
    data: mujoco.MjData
    controller: CartesianImpedanceController
    guard: ReferenceGuard
    action_space: spaces.Box
    impedance_mode: str
    _ref_pos: np.ndarray
    _ref_quat: np.ndarray
    _stream: StreamRunner

    def set_reference(
        self, position: np.ndarray, quaternion: np.ndarray, twist: np.ndarray | None = None
    ) -> GuardedReference:
        """Set the controller's reference pose (m; w, x, y, z) and twist (m/s, rad/s; None for
        zero) through the guard, which clamps it against the measured TCP pose; returns what
        the controller got. ``guard.exceeded`` then tells a skill to give up."""
        tcp, tcp_quat = tcp_pose(self)  # type: ignore[arg-type]
        return self.guard.command(
            self.controller, position, quaternion, twist, tcp, tcp_quat, float(self.data.time)
        )

    def follow_reference(
        self, stream: ReferenceStream, first: int, record: tuple[np.ndarray, np.ndarray]
    ) -> int:
        """Physics steps that follow ``stream``: step ``j`` does what :meth:`set_reference` of
        sample ``first + j`` (position, quaternion, twist), the controller's ``set_nullspace``
        of its configuration and ``physics_step`` do, bit for bit, in one compiled call, up to
        ``len(record[0])`` steps; ``record`` gets the arm's joint positions (rad) and
        velocities (rad/s) after each step (rows of two arrays).

        Returns:
            The steps run. It stops before a sample the guard would hold back or that is not
            a finite pose (the caller makes that step with :meth:`set_reference`, which
            records the limitation or raises), and after a step at which a safety monitor
            triggered or the simulation became unstable; 0 where the compiled loop does not
            apply (a realistic robot, a camera, another controller in the loop, a hook or
            :meth:`set_reference` replaced on the instance, ...).

        Raises:
            ControlError: the control law failed.
        """
        if "set_reference" in vars(self):
            return 0
        return self._stream.follow(stream, first, record, self.guard)

    def _apply_action(self, action: np.ndarray) -> None:
        """An RL action: the reference moves by it through the guard; the gripper; the gains."""
        action = checked_action(action, self.action_space.shape)
        desired = stepped_reference(self._ref_pos, self._ref_quat, action)
        guarded = self.set_reference(*desired)
        self._ref_pos, self._ref_quat = guarded.position.copy(), guarded.quaternion.copy()
        self.data.ctrl[self.scene.gripper_actuator] = gripper_command(action)
        if self.impedance_mode == "variable":
            stiffness, damping = commanded_impedance(action)
            self.controller.set_stiffness(stiffness)
            self.controller.set_damping_ratio(damping)
