"""Train a policy on the work cell's envs with Stable-Baselines3, driven by a YAML config.

Usage::

    python -m scripts.train --config configs/train/ppo_options.yaml
    python -m scripts.train --config configs/train/ppo_options.yaml --resume latest
    python -m scripts.train --config CONFIG.yaml --set budget.timesteps=2000 --set n_envs=1

The config (schema in :mod:`hybrid_env.training.config`) names the algorithm (PPO, SAC, with
HER on the goal-conditioned low-level env), the env and its arguments, the budget, the parallel
envs, the evaluation and checkpoint periods and the seed. It is validated completely before
anything runs; an invalid one exits with status 2 and a message naming the file and field.

``--set KEY=VALUE`` overrides one entry (dotted keys for nested ones; VALUE is read as YAML).
``--resume latest`` (or ``--resume PATH.zip``) continues from a checkpoint: the step count, the
simulated and wall-clock time and the learning curve go on from it, up to the config's budget.

Writes the run folder ``<output>/<name>/`` (see :mod:`hybrid_env.training.session`): checkpoints,
TensorBoard logs (``tensorboard --logdir runs``), ``curve.json`` and ``curve.png``. Prints the
last checkpoint and the last evaluation's success rate.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import yaml

from hybrid_env.training.config import load_config
from hybrid_env.training.session import train
from skills.arguments import check_value
from skills.cli import CommandError, make_parser, run_main
from skills.file_arguments import check_writable_folder, existing_file


def override(item: str) -> tuple[str, Any]:
    """One ``--set`` item ``KEY=VALUE`` as ``(KEY, VALUE read as YAML)``, for argparse.

    Raises:
        argparse.ArgumentTypeError: not ``KEY=VALUE`` with a dotted key of non-empty names, or
            a VALUE that is not YAML.
    """
    key, sep, text = item.partition("=")
    if not sep or not all(key.split(".")):
        raise argparse.ArgumentTypeError(
            f"expected KEY=VALUE (a dotted KEY such as budget.timesteps), got {item!r}"
        )
    try:
        return key, yaml.safe_load(text)
    except yaml.YAMLError as exc:
        problem = getattr(exc, "problem", None) or type(exc).__name__
        raise argparse.ArgumentTypeError(f"VALUE of {item!r} is not YAML ({problem})") from exc


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """``["a.b=1", "c=x"]`` as the nested mapping ``{"a": {"b": 1}, "c": "x"}``.

    Raises:
        CommandError: an item that is not ``KEY=VALUE`` (see :func:`override`), or a key that
            is both a value and a parent of another (``a=1`` and ``a.b=2``).
    """
    overrides: dict[str, Any] = {}
    for item in items:
        key, value = check_value("--set", override, item)
        node = overrides
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise CommandError(f"argument --set: {item!r} sets inside {part!r}, set to a value")
        node[leaf] = value
    return overrides


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (2 for an invalid config or flag)."""
    return run_main(_main, argv)


def _main(argv: list[str] | None) -> None:
    """Parse the command line, train and print the last checkpoint and evaluation."""
    parser = make_parser("scripts.train", __doc__)
    parser.add_argument(
        "--config",
        type=existing_file(".yaml", ".yml", what="training config"),
        required=True,
        help="a training config (YAML)",
    )
    parser.add_argument("--resume", help="'latest' or a checkpoint .zip to continue from")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config entry (dotted KEY, VALUE read as YAML); repeatable",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    config = load_config(args.config, parse_overrides(args.set))
    try:
        check_writable_folder(config.output, create=False)
    except argparse.ArgumentTypeError as exc:
        raise CommandError(f"{args.config}: field 'output': {exc}") from exc
    result = train(config, resume=args.resume, progress=not args.no_progress)
    last = result.curve.points[-1] if result.curve.points else None
    print(f"checkpoint: {result.checkpoint} ({result.num_timesteps} env steps)")
    if last is not None:
        print(
            f"last evaluation: {last.successes}/{last.episodes} successes "
            f"({last.success_rate:.0%}) at {last.env_steps} env steps, "
            f"{last.sim_seconds / 3600:.2f} simulated h, {last.wall_seconds / 60:.1f} min"
        )


if __name__ == "__main__":
    sys.exit(main())
