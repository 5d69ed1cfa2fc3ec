"""The perception models' settings, and the oracle models: what the robot is told of the block
and its slot from the truth.

Two oracle models, after the published system: ``exact`` reports the true pose;
``position_only`` reports only the position (x, y, z) of the object, as a limited perception
system would, with an optional constant bias and Gaussian noise (one draw per object and
episode); its orientation is unknown and reported as the identity quaternion, which carries no
information. The camera models (``camera``: positions, ``camera_pose``: with the yaw) estimate
from a simulated depth camera's images (:mod:`hybrid_env.perception.camera`).

Frames and units: world frame, metres; quaternions (w, x, y, z).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybrid_env.perception.errors import PerceptionSpecError

ORACLE_MODES: tuple[str, ...] = ("exact", "position_only")
"""The perceptions that read the simulator's truth."""
CAMERA_MODES: tuple[str, ...] = ("camera", "camera_pose")
"""The perceptions that estimate from the overhead depth camera's images."""
PERCEPTION_MODES: tuple[str, ...] = ORACLE_MODES + CAMERA_MODES
IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])


@dataclass(frozen=True)
class PerceivedPose:
    """A perceived object pose.

    Attributes:
        position: (3,) position in the world frame (m).
        quat: (4,) orientation (w, x, y, z); the identity when ``has_orientation`` is False.
        has_orientation: whether ``quat`` is a measurement.
    """

    position: np.ndarray
    quat: np.ndarray
    has_orientation: bool


@dataclass(frozen=True)
class Perception:
    """A perception model.

    Args:
        mode: one of :data:`PERCEPTION_MODES`.
        noise_std: standard deviation (m) of zero-mean Gaussian noise added to each position
            coordinate, drawn once per object and episode (``position_only`` only).
        bias: (3,) constant position offset (m) (``position_only`` only).
    """

    mode: str = "exact"
    noise_std: float = 0.0
    bias: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if self.mode not in PERCEPTION_MODES:
            raise PerceptionSpecError(
                f"unknown perception {self.mode!r}; accepted values: {', '.join(PERCEPTION_MODES)}"
            )
        if not np.isfinite(self.noise_std) or self.noise_std < 0.0:
            raise PerceptionSpecError(f"noise_std must be finite and >= 0 m, got {self.noise_std}")
        bias = np.asarray(self.bias, dtype=float)
        if bias.shape != (3,) or not np.all(np.isfinite(bias)):
            raise PerceptionSpecError(f"bias must be three finite numbers (m), got {self.bias!r}")
        if self.mode != "position_only" and (self.noise_std > 0.0 or np.any(bias != 0.0)):
            raise PerceptionSpecError("noise_std and bias apply to 'position_only' perception only")

    def draw_error(self, rng: np.random.Generator) -> np.ndarray:
        """One perception error (3,) in metres: the bias plus a noise draw.

        The env draws one per object and episode (one look of a camera at the scene) and adds
        it to every report of that object.
        """
        if self.mode != "position_only":
            return np.zeros(3)
        noise = rng.normal(0.0, self.noise_std, 3) if self.noise_std > 0.0 else np.zeros(3)
        return np.asarray(self.bias, dtype=float) + noise

    def observe(self, position: np.ndarray, quat: np.ndarray, error: np.ndarray) -> PerceivedPose:
        """Perceive an object at a true world pose (``position`` m, ``quat`` w-x-y-z).

        Args:
            position: true position (m).
            quat: true orientation (w, x, y, z).
            error: this object's perception error from :meth:`draw_error` (m).

        Raises:
            PerceptionSpecError: a camera mode (served by
                :class:`~hybrid_env.perception.camera.perception.CameraPerception`).
        """
        if self.mode in CAMERA_MODES:
            raise PerceptionSpecError(f"{self.mode!r} perception estimates from camera images")
        if self.mode == "exact":
            return PerceivedPose(np.array(position, dtype=float), np.array(quat, dtype=float), True)
        perceived = np.asarray(position, dtype=float) + error
        return PerceivedPose(perceived, IDENTITY_QUAT.copy(), False)
