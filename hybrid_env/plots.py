"""Figures of assembly runs: the 3-D TCP path, coloured by the kind of option that drove it.

As in the published Figs. 5, 7, 10 and 12: planned segments red, DMP segments yellow; straight
moves grey, gripper actions black. Start and end are marked, with the TCP's axes there (x red,
y green, z blue — z is the approach direction, y the fingers' closing direction) when the log
has orientations. World frame, metres.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import mujoco
import numpy as np
from matplotlib.figure import Figure

from hybrid_env.options import TrajectoryLog
from skills.fileio import atomic_write

COLOURS = {"plan": "#d62728", "dmp": "#e6b800", "move": "#7f7f7f", "gripper": "#000000"}
AXIS_COLOURS = ("#e41a1c", "#4daf4a", "#377eb8")
AXIS_LENGTH = 0.06
"""Length (m) of the TCP axes drawn at the start and the end."""
LABELS = {
    "plan": "planned (reach)",
    "dmp": "DMP (fine)",
    "move": "straight move",
    "gripper": "gripper",
}


def plot_trajectory(
    log: TrajectoryLog, path: str | os.PathLike[str], title: str = "TCP trajectory"
) -> Path:
    """Write a PNG of the 3-D TCP path of ``log`` to ``path`` (atomically)."""
    points = np.asarray(log.positions)
    kinds = np.asarray(log.kinds)
    figure = Figure(figsize=(7, 6))
    axes = figure.add_subplot(projection="3d")
    shown: set[str] = set()
    start = 0
    for end in [*np.flatnonzero(kinds[1:] != kinds[:-1]) + 1, len(kinds)]:
        kind = str(kinds[start])
        segment = points[max(start - 1, 0) : end]
        axes.plot(
            segment[:, 0],
            segment[:, 1],
            segment[:, 2],
            color=COLOURS.get(kind, "#1f77b4"),
            linewidth=2.0,
            label=None if kind in shown else LABELS.get(kind, kind),
        )
        shown.add(kind)
        start = end
    axes.scatter(*points[0], color="green", s=40, label="start")
    axes.scatter(*points[-1], color="blue", s=40, label="end")
    if len(log.quaternions) == len(points):
        for index in (0, -1):
            rotation = np.empty(9)
            mujoco.mju_quat2Mat(rotation, np.asarray(log.quaternions[index], dtype=float))
            frame = rotation.reshape(3, 3) * AXIS_LENGTH
            for column, colour in enumerate(AXIS_COLOURS):
                axes.quiver(*points[index], *frame[:, column], color=colour, linewidth=1.5)
    axes.set_xlabel("x (m)")
    axes.set_ylabel("y (m)")
    axes.set_zlabel("z (m)")
    axes.set_title(title)
    axes.legend(loc="upper left", fontsize=8)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=120, bbox_inches="tight")
    return atomic_write(path, lambda handle: handle.write(buffer.getvalue()))
