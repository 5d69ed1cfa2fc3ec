"""Plot learning curves of training runs side by side and collect them in one folder.

Usage::

    python -m scripts.plot_learning_curves runs/ppo_options/curve.json \
        runs/sac_her_lowlevel/curve.json --out docs/results/training

Writes ``<out>/learning_curves.png`` (evaluation success against env steps, simulated time and
wall-clock time; see :func:`hybrid_env.training.curves.plot_curves`) and a copy of every curve
as ``<out>/<name>.json``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hybrid_env.errors import HybridEnvError
from hybrid_env.training.curves import LearningCurve, plot_curves
from skills.errors import FileFormatError


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("curves", nargs="+", type=Path, help="curve.json files of runs")
    parser.add_argument("--out", type=Path, required=True, help="the output folder")
    args = parser.parse_args(argv)
    try:
        curves = [LearningCurve.load(path) for path in args.curves]
    except (HybridEnvError, FileFormatError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for curve in curves:
        curve.save(args.out / f"{curve.name}.json")
    print(plot_curves(curves, args.out / "learning_curves.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
