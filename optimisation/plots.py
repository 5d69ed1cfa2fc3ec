"""Figures of a learning session (matplotlib, headless: ``Figure`` objects on the Agg canvas).

- :func:`plot_learning_curve`: the cost of the mean after every update, per weighted component
  and in total, over the spread of the sampled costs.
- :func:`plot_rollouts`: the rollouts of one update side by side for several exploration
  magnitudes (the published Fig. C.2 shows σ = 1 and σ = 20).
- :func:`plot_trajectories`: end-effector paths, e.g. the initial and the optimised DMP with the
  demonstration (the published Fig. C.1b).

Positions are drawn in metres (3-D paths in a 3-D axes, 2-D paths in the plane, 1-D paths over
time). Every file is written atomically as PNG.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import NDArray

from optimisation.records import UpdateRecord, learning_curve
from skills.fileio import atomic_write

FloatArray = NDArray[np.float64]


def save_figure(figure: Figure, path: str | os.PathLike[str]) -> Path:
    """Write ``figure`` as PNG atomically (the folder is created)."""
    return atomic_write(path, lambda handle: figure.savefig(handle, format="png", dpi=120))


def plot_learning_curve(
    records: Sequence[UpdateRecord], path: str | os.PathLike[str], title: str = ""
) -> Path:
    """Cost of the mean per update (each component and the total, log scale) and the range of
    the sampled totals of each update."""
    curve = learning_curve(records)
    updates = np.arange(len(records))
    figure = Figure(figsize=(7.0, 4.5))
    axes = figure.add_subplot()
    low = [float(r.costs.total.min()) for r in records[1:]]
    high = [float(r.costs.total.max()) for r in records[1:]]
    if low:
        axes.fill_between(updates[1:], low, high, color="0.85", label="samples (min-max)")
    for name, values in curve.items():
        style = {"color": "k", "linewidth": 2.0} if name == "total" else {"linewidth": 1.2}
        axes.plot(updates, values, label=name, **style)
    if np.all(np.concatenate([*curve.values(), np.array(low)]) > 0.0):
        axes.set_yscale("log")
    axes.set_xlabel("update")
    axes.set_ylabel("cost of the mean (weighted)")
    axes.set_title(title or "learning curve")
    axes.legend(fontsize="small")
    axes.grid(alpha=0.3)
    return save_figure(figure, path)


def _draw(axes: Axes, path: FloatArray, dt: float, **style: object) -> None:
    """One path (T, d) into an axes made for its dimension."""
    if path.shape[1] == 1:
        axes.plot(dt * np.arange(len(path)), path[:, 0], **style)
    elif path.shape[1] == 2:
        axes.plot(path[:, 0], path[:, 1], **style)
    else:
        axes.plot(path[:, 0], path[:, 1], path[:, 2], **style)


def _axes(figure: Figure, rows: int, cols: int, index: int, dims: int) -> Axes:
    axes = figure.add_subplot(rows, cols, index, projection="3d" if dims == 3 else None)
    labels = {1: ("t (s)", "y (m)"), 2: ("x (m)", "y (m)"), 3: ("x (m)", "y (m)")}[dims]
    axes.set_xlabel(labels[0])
    axes.set_ylabel(labels[1])
    if dims == 3:
        axes.set_zlabel("z (m)")
    return axes


def plot_rollouts(
    panels: Mapping[str, FloatArray],
    path: str | os.PathLike[str],
    dt: float,
    *,
    mean: Mapping[str, FloatArray] | None = None,
    reference: FloatArray | None = None,
    title: str = "",
) -> Path:
    """Sampled rollouts side by side, one panel per entry (e.g. ``"σ = 1"``).

    Args:
        panels: label -> rollouts (B, T, d) in m.
        path: the PNG file.
        dt: sampling step (s), for 1-D paths drawn over time.
        mean: label -> the rollout (T, d) of the distribution's mean, drawn bold.
        reference: (R, d) the demonstration, drawn dashed in every panel.
        title: the figure title.
    """
    figure = Figure(figsize=(5.0 * len(panels), 4.5))
    for k, (label, rollouts) in enumerate(panels.items(), start=1):
        axes = _axes(figure, 1, len(panels), k, rollouts.shape[2])
        for rollout in rollouts:
            _draw(axes, rollout, dt, color="tab:blue", alpha=0.35, linewidth=0.8)
        if mean is not None and label in mean:
            _draw(axes, mean[label], dt, color="k", linewidth=2.0, label="mean")
        if reference is not None:
            _draw(axes, reference, dt, color="tab:red", linestyle="--", label="demonstration")
        axes.set_title(label)
        if mean is not None or reference is not None:
            axes.legend(fontsize="small")
    if title:
        figure.suptitle(title)
    return save_figure(figure, path)


def plot_trajectories(
    paths: Mapping[str, FloatArray], path: str | os.PathLike[str], dt: float, title: str = ""
) -> Path:
    """End-effector paths (T, d) in m in one axes, labelled (e.g. initial and optimised DMP)."""
    dims = next(iter(paths.values())).shape[1]
    figure = Figure(figsize=(6.0, 5.0))
    axes = _axes(figure, 1, 1, 1, dims)
    for label, positions in paths.items():
        _draw(axes, positions, dt, label=label, linewidth=1.5)
    axes.legend(fontsize="small")
    axes.set_title(title or "end-effector path")
    return save_figure(figure, path)
