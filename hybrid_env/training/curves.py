"""Learning curves: evaluation success against env steps, simulated and wall-clock time.

A curve file (``<run>/curve.json``, and the README's ``docs/results/training/*.json``)::

    {"version": 1, "kind": "learning_curve", "name": ..., "algorithm": ..., "env": ...,
     "points": [{"env_steps": ..., "sim_seconds": ..., "wall_seconds": ...,
                 "episodes": ..., "successes": ..., "mean_return": ...}, ...]}

``sim_seconds`` is the simulated time (s) of every training env together when the evaluation
started, ``wall_seconds`` the wall-clock time (s) of the run then, evaluations included.
"""

from __future__ import annotations

import io
import json
import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

from matplotlib.figure import Figure

from skills.fileio import atomic_write, atomic_write_text, read_json

CURVE_KIND = "learning_curve"
CURVE_VERSION = 1


@dataclass(frozen=True)
class CurvePoint:
    """One evaluation of a training run.

    Attributes:
        env_steps: training env steps so far (all envs).
        sim_seconds: simulated time (s) of the training envs so far.
        wall_seconds: wall-clock time (s) of the run so far.
        episodes: evaluation episodes.
        successes: evaluation episodes that placed the block.
        mean_return: mean undiscounted evaluation return.
    """

    env_steps: int
    sim_seconds: float
    wall_seconds: float
    episodes: int
    successes: int
    mean_return: float

    @property
    def success_rate(self) -> float:
        """Successes per episode, in [0, 1]."""
        return self.successes / self.episodes if self.episodes else 0.0


@dataclass(frozen=True)
class LearningCurve:
    """The evaluations of one run, in order."""

    name: str
    algorithm: str
    env: str
    points: tuple[CurvePoint, ...]

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the curve as JSON, atomically."""
        data = {
            "version": CURVE_VERSION,
            "kind": CURVE_KIND,
            "name": self.name,
            "algorithm": self.algorithm,
            "env": self.env,
            "points": [asdict(point) for point in self.points],
        }
        return atomic_write_text(path, json.dumps(data, indent=1) + "\n")

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> LearningCurve:
        """Read a curve file.

        Raises:
            FileFormatError: unreadable, or of another kind or version.
        """
        data = read_json(path, CURVE_VERSION, CURVE_KIND)
        points = tuple(CurvePoint(**point) for point in data["points"])
        return cls(data["name"], data["algorithm"], data["env"], points)


def plot_curves(curves: Sequence[LearningCurve], path: str | os.PathLike[str]) -> Path:
    """Plot evaluation success (%) against env steps, simulated hours and wall-clock minutes,
    one line per curve, and write the PNG atomically."""
    figure = Figure(figsize=(12.0, 3.6), layout="constrained")
    axes = figure.subplots(1, 3, sharey=True)
    panels = (
        ("env steps (log)", lambda p: p.env_steps, True),
        ("simulated time of the training envs (h)", lambda p: p.sim_seconds / 3600.0, False),
        ("wall-clock time (min)", lambda p: p.wall_seconds / 60.0, False),
    )
    for axis, (label, x_of, log) in zip(axes, panels, strict=True):
        for curve in curves:
            xs = [x_of(point) for point in curve.points]
            ys = [100.0 * point.success_rate for point in curve.points]
            axis.plot(xs, ys, marker="o", markersize=3, label=f"{curve.algorithm}: {curve.name}")
        if log:
            axis.set_xscale("symlog", linthresh=100.0)
        axis.set_xlabel(label)
        axis.set_ylim(-3.0, 103.0)
        axis.grid(alpha=0.3)
    axes[0].set_ylabel("evaluation success (%)")
    axes[0].legend(loc="center left", fontsize=8)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110)
    return atomic_write(path, lambda handle: handle.write(buffer.getvalue()))
