"""The TCP path that the options of a run drove, for plots and benchmarks."""

from __future__ import annotations

import mujoco
import numpy as np

from skills import spatial

LOG_INTERVAL = 10
"""Physics steps (1 ms each at the work cell's 1 kHz) between two samples of the log: 10 ms."""


class TrajectoryLog:
    """The TCP path of a run, sampled every 10 ms, with the kind of option that drove it.

    :meth:`count` counts the physics steps and samples every :data:`LOG_INTERVAL`;
    :meth:`sample` keeps the TCP's rotation matrix and :attr:`quaternions` converts the samples
    not yet converted in one batch when read (:func:`skills.spatial.from_matrix`, the same
    numbers as one call per sample, at a small part of their cost).

    Args:
        positions: TCP positions (m, world).
        kinds: ``"plan"``, ``"dmp"``, ``"move"`` or ``"gripper"`` for each position.
        quaternions: TCP orientations (w, x, y, z, world) for each position.
    """

    def __init__(
        self,
        positions: list[np.ndarray] | None = None,
        kinds: list[str] | None = None,
        quaternions: list[np.ndarray] | None = None,
    ) -> None:
        self.positions: list[np.ndarray] = [] if positions is None else positions
        self.kinds: list[str] = [] if kinds is None else kinds
        self._quaternions: list[np.ndarray] = [] if quaternions is None else quaternions
        self._matrices: list[np.ndarray] = []
        self._steps = 0

    @property
    def room(self) -> int:
        """Physics steps until the next sample (1 to :data:`LOG_INTERVAL`)."""
        return LOG_INTERVAL - self._steps % LOG_INTERVAL

    def count(self, steps: int, data: mujoco.MjData, site: int, kind: str) -> bool:
        """Count ``steps`` physics steps just run (at most :attr:`room`) and sample the TCP
        ``site`` of ``data`` if they end at a multiple of :data:`LOG_INTERVAL`; whether they
        did."""
        self._steps += steps
        if not steps or self._steps % LOG_INTERVAL:
            return False
        self.sample(data.site_xpos[site], data.site_xmat[site], kind)
        return True

    def sample(self, position: np.ndarray, rotation: np.ndarray, kind: str) -> None:
        """Add a sample: TCP position (m, world), its rotation matrix (3, 3 or row-major 9,
        world; copied) and the kind of option that drove it."""
        self.positions.append(np.array(position, dtype=float))
        self.kinds.append(kind)
        self._matrices.append(np.array(rotation, dtype=float).reshape(9))

    @property
    def quaternions(self) -> list[np.ndarray]:
        """TCP orientations (w, x, y, z, world, ``w >= 0``) for each position."""
        if self._matrices:
            self._quaternions.extend(spatial.from_matrix(np.stack(self._matrices)))
            self._matrices.clear()
        return self._quaternions

    def __repr__(self) -> str:
        return f"TrajectoryLog({len(self.positions)} samples)"
