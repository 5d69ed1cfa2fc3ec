"""What one run of the strategy benchmark varies in every one of its episodes, beside the grid's
axes (strategy, robot, robot model, perception, condition, seed):

- ``perception_bias`` (3,) m, world: a systematic error, as a camera calibration error, added
  to every position that position-only perception reports;
- ``perception_noise`` m: the standard deviation of position-only perception's Gaussian error,
  one draw per object and episode (:class:`hybrid_env.perception.Perception`);
- ``site_yaw`` rad: the assembly site turned by this yaw about the vertical (the env's
  ``place_yaw = (y, y)``); only strategies told the orientation (exact, ``camera_pose``) know;
- ``patch_seeds``: episode ``k`` builds Voronoi patch ``k`` (``block_seed = k``) instead of
  the default patch 0, so N episodes meet N block shapes.

Exact and camera perception ignore the bias and the noise (they have none, or their own). Each
journaled episode carries its run's variations, and a run refuses a journal of other ones.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from benchmarks.compare_strategies.errors import GridError
from hybrid_env.evaluation import NO_BIAS, EpisodeRecord

MAX_NOISE = 0.05
"""The largest perception noise accepted (m, standard deviation)."""
ORACLE_NOISE_PERCEPTION = "position_only"
"""The perception that the bias and the noise apply to."""


@dataclass(frozen=True)
class Variations:
    """A run's episode variations (see the module docstring; SI units, radians)."""

    perception_bias: tuple[float, float, float] = NO_BIAS
    perception_noise: float = 0.0
    site_yaw: float = 0.0
    patch_seeds: bool = False

    @classmethod
    def checked(
        cls,
        perception_bias: Sequence[float] = NO_BIAS,
        perception_noise: float = 0.0,
        site_yaw: float = 0.0,
        patch_seeds: bool = False,
    ) -> Variations:
        """The variations, each checked.

        Raises:
            GridError: a bias that is not three finite numbers, a noise outside
                [0, :data:`MAX_NOISE`] m or a site yaw outside [-π, π] rad (or not finite).
        """
        values = np.asarray(perception_bias, dtype=float)
        if values.shape != (3,) or not np.all(np.isfinite(values)):
            raise GridError(
                f"perception bias must be three finite numbers x, y, z (m), got {perception_bias}"
            )
        noise = float(perception_noise)
        if not 0.0 <= noise <= MAX_NOISE:  # NaN fails too
            raise GridError(
                f"perception noise must be a standard deviation from 0 to {MAX_NOISE} m, "
                f"got {perception_noise}"
            )
        yaw = float(site_yaw)
        if not -math.pi <= yaw <= math.pi:
            raise GridError(f"site yaw must be an angle from -pi to pi rad, got {site_yaw}")
        x, y, z = (float(v) for v in values)
        return cls((x, y, z), noise, yaw, bool(patch_seeds))

    @classmethod
    def of_record(cls, record: EpisodeRecord) -> Variations:
        """The variations ``record`` was run under."""
        return cls(
            record.perception_bias, record.perception_noise, record.site_yaw, record.patch_seeds
        )

    def differences(self, found: Variations) -> list[str]:
        """``"<name> <found> (this run: <mine>)"`` for every variation where ``found`` differs."""
        names = ("perception bias", "perception noise", "site yaw", "patch seeds")
        pairs = zip(names, _values(found), _values(self), strict=True)
        return [
            f"{name} {theirs} (this run: {mine})" for name, theirs, mine in pairs if theirs != mine
        ]

    @property
    def beyond_perception(self) -> bool:
        """Whether a variation of the scene is set (site yaw, patch seeds), not only of the
        perception (bias, noise)."""
        return bool(self.site_yaw or self.patch_seeds)

    def describe(self) -> str:
        """The variations other than none in one line for a report, e.g. ``"episode
        variations: perception noise 5.0 mm, site yaw 10.0 deg"``; empty without any."""
        parts = []
        if self.perception_bias != NO_BIAS:
            bias = ", ".join(f"{1e3 * v:.1f}" for v in self.perception_bias)
            parts.append(f"perception bias ({bias}) mm")
        if self.perception_noise:
            parts.append(f"perception noise {1e3 * self.perception_noise:.1f} mm")
        if self.site_yaw:
            parts.append(f"site yaw {math.degrees(self.site_yaw):.1f} deg")
        if self.patch_seeds:
            parts.append("patch k in episode k")
        return f"episode variations: {', '.join(parts)}" if parts else ""

    def episode_arguments(self, perception: str, seed: int) -> dict[str, Any]:
        """The :func:`hybrid_env.strategies.run_episode` arguments of an episode with
        ``perception`` and ``seed``: the bias, and the noise, site yaw and patch only where set
        (an episode without them is drawn exactly as before they existed; the learned strategy
        gets a noise of 0 in its stead, :func:`~benchmarks.compare_strategies.grid.run_one`)."""
        oracle = perception == ORACLE_NOISE_PERCEPTION
        arguments: dict[str, Any] = {"perception_bias": self.perception_bias if oracle else NO_BIAS}
        if oracle and self.perception_noise:
            arguments["perception_noise"] = self.perception_noise
        if self.site_yaw:
            arguments["place_yaw"] = (self.site_yaw, self.site_yaw)
        if self.patch_seeds:
            arguments["block_seed"] = int(seed)
        return arguments

    def record_fields(self) -> dict[str, Any]:
        """The variations as :class:`~hybrid_env.evaluation.EpisodeRecord` fields."""
        return {
            "perception_bias": self.perception_bias,
            "perception_noise": self.perception_noise,
            "site_yaw": self.site_yaw,
            "patch_seeds": self.patch_seeds,
        }

    def to_json(self) -> dict[str, Any]:
        """The variations as plain JSON data (the bias as a list)."""
        return self.record_fields() | {"perception_bias": list(self.perception_bias)}


def _values(variations: Variations) -> tuple[Any, ...]:
    return (
        variations.perception_bias,
        variations.perception_noise,
        variations.site_yaw,
        variations.patch_seeds,
    )
