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
A checkpoint that cannot resume the run (a corrupt or truncated zip, a sidecar that does not
match it or the config, none at all for ``latest``) is refused with status 2 before anything is
written.

Ctrl-C (SIGINT) or SIGTERM stops the run at its next env step: it writes a checkpoint of that
step (as the periodic ones), prints the command that resumes it and exits with status 128 +
the signal's number (130 for Ctrl-C, 143 for SIGTERM: the shell's convention, as the
benchmarks do).

Writes the run folder ``<output>/<name>/`` (see :mod:`hybrid_env.training.session`): checkpoints,
TensorBoard logs (``tensorboard --logdir runs``), ``curve.json`` and ``curve.png``. Prints the
last checkpoint and the last evaluation's success rate.
"""

from __future__ import annotations

import argparse
import shlex
import signal
import sys
from pathlib import Path
from typing import Any

import yaml

from hybrid_env.training.checkpoints import CheckpointError
from hybrid_env.training.config import load_config
from hybrid_env.training.ray_vec_env import EnvActorDiedError
from hybrid_env.training.session import train
from skills.arguments import check_value
from skills.cli import EXIT_OK, CommandError, make_parser, run_main
from skills.file_arguments import check_writable_folder, existing_file

EXIT_INTERRUPTED = 128 + signal.SIGINT
"""Exit status of a run stopped by Ctrl-C (SIGINT); a signal ``s`` in general gives ``128 + s``."""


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


def resume_command(args: argparse.Namespace, checkpoint: Path) -> str:
    """The shell command that resumes the run of ``args`` (this command's parsed arguments)
    from ``checkpoint``: the same config and overrides, ``--resume CHECKPOINT``."""
    words = ["python", "-m", "scripts.train", "--config", str(args.config)]
    for item in args.set:
        words += ["--set", item]
    if args.no_progress:
        words.append("--no-progress")
    return shlex.join([*words, "--resume", str(checkpoint)])


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (2 for an invalid config, flag or
    checkpoint, 1 when a training env's Ray actor died, 128 + the signal's number when a signal
    stopped the run)."""
    try:
        return run_main(_main, argv, failures=(EnvActorDiedError,))
    except KeyboardInterrupt:
        print("interrupted before training started: nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED


def _main(argv: list[str] | None) -> int:
    """Parse the command line, train and print the last checkpoint and evaluation."""
    parser = make_parser("scripts.train", __doc__)
    parser.add_argument(
        "--config",
        type=existing_file(".yaml", ".yml", what="training config"),
        required=True,
        help="a training config (YAML)",
    )
    parser.add_argument(
        "--resume",
        metavar="latest|PATH.zip",
        help="continue from the run folder's newest checkpoint or from this one (none: a fresh "
        "run)",
    )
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
    try:
        result = train(config, resume=args.resume, progress=not args.no_progress)
    except CheckpointError as exc:
        message = str(exc).removeprefix(f"{args.resume}: ")  # the value is named once
        raise CommandError(f"--resume {args.resume}: {message}") from exc
    last = result.curve.points[-1] if result.curve.points else None
    if result.interrupted is not None:
        print(f"stopped by {result.interrupted.name} at {result.num_timesteps} env steps")
    print(f"checkpoint: {result.checkpoint} ({result.num_timesteps} env steps)")
    if last is not None:
        print(
            f"last evaluation: {last.successes}/{last.episodes} successes "
            f"({last.success_rate:.0%}) at {last.env_steps} env steps, "
            f"{last.sim_seconds / 3600:.2f} simulated h, {last.wall_seconds / 60:.1f} min"
        )
    if result.interrupted is not None:
        print(f"resume with: {resume_command(args, result.checkpoint)}")
        return 128 + int(result.interrupted)
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
