"""Plot learning curves of training runs side by side and collect them in one folder.

Usage::

    python -m scripts.plot_learning_curves runs/ppo_options/curve.json \
        runs/sac_her_lowlevel/curve.json --out docs/results/training

Writes ``<out>/learning_curves.png`` (evaluation success against env steps, simulated time and
wall-clock time; see :func:`hybrid_env.training.curves.plot_curves`) and a copy of every curve
as ``<out>/<name>.json``.
"""

from __future__ import annotations

import sys

from hybrid_env.training.curves import LearningCurve, plot_curves
from skills.cli import make_parser, run_main
from skills.file_arguments import existing_file, loadable, output_folder


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (2 for an unreadable curve)."""
    return run_main(_main, argv)


def _main(argv: list[str] | None) -> None:
    """Parse the command line, copy the curves and plot them."""
    parser = make_parser("scripts.plot_learning_curves", __doc__)
    parser.add_argument(
        "curves",
        nargs="+",
        type=loadable(existing_file(".json", what="curve"), LearningCurve.load, "curve"),
        help="curve.json files of runs",
    )
    parser.add_argument("--out", type=output_folder(), required=True, help="the output folder")
    args = parser.parse_args(argv)
    curves = [LearningCurve.load(path) for path in args.curves]
    for curve in curves:
        curve.save(args.out / f"{curve.name}.json")
    print(plot_curves(curves, args.out / "learning_curves.png"))


if __name__ == "__main__":
    sys.exit(main())
