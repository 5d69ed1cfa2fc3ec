"""The simulated person's hand: a spring-damper grip on the TCP.

Headless, a simulated person's hand (:class:`SimulatedHand`) grips the gripper at the TCP and
pulls it with a spring-damper wrench toward a human-like path
(:func:`~hybrid_env.teaching.hand_path.plan_hand_path`),

.. math::  F = K_t (p_h - p) + D_t (v_h - v), \\qquad
           τ = K_r \\, \\mathrm{rotvec}(q_h ⊗ \\bar q) + D_r (ω_h - ω),

applied at the TCP point of the gripper body (``mj_applyFT`` into ``qfrc_applied``, by
:func:`~hybrid_env.teaching.recording.teach`).

Frames and units: world frame; metres, radians, seconds, newtons; quaternions (w, x, y, z).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hybrid_env.teaching.hand_path import HandPath
from hybrid_env.teaching.human import check_positive
from skills.spatial import FloatArray


@dataclass(frozen=True)
class SimulatedHand:
    """The operator's grip on the TCP: a spring-damper wrench toward the hand's pose.

    Attributes:
        stiffness: translational stiffness ``K_t`` (N/m).
        damping: translational damping ``D_t`` (N·s/m).
        rotational_stiffness: rotational stiffness ``K_r`` (N·m/rad).
        rotational_damping: rotational damping ``D_r`` (N·m·s/rad).

    Raises:
        HumanModelError: a non-positive stiffness or a negative damping.
    """

    stiffness: float = 400.0
    damping: float = 40.0
    rotational_stiffness: float = 20.0
    rotational_damping: float = 1.0

    def __post_init__(self) -> None:
        check_positive("stiffness", self.stiffness, "N/m")
        check_positive("rotational_stiffness", self.rotational_stiffness, "N·m/rad")
        check_positive("damping", self.damping, "N·s/m", allow_zero=True)
        check_positive("rotational_damping", self.rotational_damping, "N·m·s/rad", allow_zero=True)

    def wrench(
        self,
        position: FloatArray,
        quaternion: FloatArray,
        twist: FloatArray,
        hand: HandPath,
        k: int,
    ) -> tuple[FloatArray, FloatArray]:
        """Force (N) and torque (N·m), world frame, that the hand at sample ``k`` exerts.

        Args:
            position: TCP position (3,), m.
            quaternion: TCP attitude (4,), w-x-y-z.
            twist: TCP angular then linear velocity (6,), rad/s and m/s, world axes (the
                layout of ``mj_objectVelocity``).
            hand: the hand path.
            k: the sample index.
        """
        rotation = np.empty(3)
        error = np.empty(4)
        inverse = np.empty(4)
        mujoco.mju_negQuat(inverse, quaternion)
        mujoco.mju_mulQuat(error, hand.quaternion[k], inverse)
        mujoco.mju_quat2Vel(rotation, error, 1.0)
        force = self.stiffness * (hand.position[k] - position) + self.damping * (
            hand.velocity[k] - twist[3:]
        )
        torque = self.rotational_stiffness * rotation + self.rotational_damping * (
            hand.angular_velocity[k] - twist[:3]
        )
        return force, torque
