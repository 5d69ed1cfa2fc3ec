"""The TCP path that the options of a run drove, for plots and benchmarks."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

LOG_INTERVAL = 10
"""Physics steps (1 ms each at the work cell's 1 kHz) between two samples of the log: 10 ms."""


@dataclass
class TrajectoryLog:
    """The TCP path of a run, sampled every 10 ms, with the kind of option that drove it.

    Attributes:
        positions: TCP positions (m, world).
        kinds: ``"plan"``, ``"dmp"``, ``"move"`` or ``"gripper"`` for each position.
        quaternions: TCP orientations (w, x, y, z, world) for each position.
    """

    positions: list[np.ndarray] = field(default_factory=list)
    kinds: list[str] = field(default_factory=list)
    quaternions: list[np.ndarray] = field(default_factory=list)
