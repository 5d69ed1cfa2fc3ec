"""Record a kinesthetic demonstration of a fine skill (or of the whole assembly) in simulation.

Headless (the default): a simulated operator's hand guides the arm, in gravity-compensation
mode, along a human-like path (minimum-jerk segments, hesitations, overshoot, tremor) drawn
from ``--seed`` (:mod:`hybrid_env.teaching`)::

    python -m scripts.record_demonstration --robot iiwa14 --kind grasp --seed 0

Interactive (``--interactive``, needs a display)::

    python -m scripts.record_demonstration --kind grasp --interactive [--out PATH.npz]

The MuJoCo viewer opens framed on the arm and the work cell, the arm in gravity-compensation
mode at the kind's start configuration. Viewer keys (also shown in the window)::

    F10                              start a recording; again: stop it and write the file
    F12                              open / close the gripper
    double-click the gripper         select it
    Ctrl + right mouse drag          pull it (Ctrl + left drag twists it)
    left / right drag, scroll        orbit / pan / zoom the view
    Tab / Shift + Tab                show the viewer's left / right panel
    close the window, or Ctrl + Q    quit (a recording still running is stopped and written)

The bottom left corner of the window shows that gravity compensation is on, whether a
recording runs (``recording: ON`` with its duration so far, s), the gripper (open
or closed) and the last file written (duration, path length, samples); ``--sample-rate`` sets
the recording rate (Hz).

Kinds and where they start (stored configurations of ``configs/configurations/<robot>.yaml``):
``grasp`` (from ``grasp`` down to the feeder block's grasp), ``place`` (from ``assembly`` down
to the placing pose above the slot) and ``assembly`` (from ``home``: the whole pick and place in
one demonstration, for the DMP-only strategy). The file goes to ``--out`` (default
``configs/demonstrations/<robot>/<kind>.npz``), written atomically; the script prints its
duration, path length and sample count.

The committed demonstrations are reproduced by::

    for robot in iiwa14 iiwa7; do for kind in grasp place assembly; do
        python -m scripts.record_demonstration --robot $robot --kind $kind --seed 0
    done; done

(up to the gripper's first close within 0.2 mm; after it within about 2 mm, as the committed
files were recorded before the gripper's stiffer pads and damped finger.)

Exit status: 0 on success, 1 when the recording failed or a file's contents were rejected, 2
for a usage error or a rejected argument (a seed or rate out of range, a missing configuration
file, a demonstration file that cannot be written: all checked before anything runs).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from hybrid_env.display import NoDisplayError
from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
from hybrid_env.resources import config_path
from hybrid_env.robot import ARM_JOINTS, ROBOT_NAMES
from hybrid_env.scene import Scene
from hybrid_env.teaching import (
    DEFAULT_SAMPLE_RATE,
    KINDS,
    START_CONFIGURATIONS,
    DemonstratorError,
    TeachingError,
    demonstrate,
    teach_interactive,
)
from hybrid_env.teaching.recording import MIN_SAMPLE_RATE
from skills.arguments import check_value, finite_float, seed_integer
from skills.cli import CommandFailedError, make_parser, run_main
from skills.configurations import ConfigurationError, ConfigurationStore
from skills.demonstrations import Demonstration
from skills.errors import FileFormatError
from skills.file_arguments import existing_file, output_file

CONFIG_DIR = config_path("configurations")
DEMONSTRATION_DIR = config_path("demonstrations")


def default_out(robot: str, kind: str) -> Path:
    """``configs/demonstrations/<robot>/<kind>.npz``."""
    return DEMONSTRATION_DIR / robot / f"{kind}.npz"


def load_configurations(scene: Scene, path: Path | None = None) -> dict[str, np.ndarray]:
    """The stored joint configurations (rad) of the scene's robot by name.

    Args:
        scene: the work cell (its robot's name and joint limits).
        path: the configuration file; default ``configs/configurations/<robot>.yaml``.

    Raises:
        CommandFailedError: the file is missing, corrupt or of another robot.
    """
    robot = scene.robot
    path = CONFIG_DIR / f"{robot.name}.yaml" if path is None else path
    if not path.is_file():
        raise CommandFailedError(f"configuration file {path} does not exist")
    limits = robot.limits
    try:
        store = ConfigurationStore(path, robot.name, ARM_JOINTS, limits.lower, limits.upper)
        return {name: store.get(name) for name in store.names()}
    except (ConfigurationError, FileFormatError) as exc:
        raise CommandFailedError(str(exc)) from exc


def summary(demonstration: Demonstration) -> str:
    """Duration, path length and sample count of a demonstration, one line."""
    rate = (len(demonstration) - 1) / demonstration.duration
    return (
        f"duration {demonstration.duration:.2f} s, path length {demonstration.path_length:.3f} m, "
        f"{len(demonstration)} samples ({rate:.0f} Hz)"
    )


def _parser() -> argparse.ArgumentParser:
    parser = make_parser("scripts.record_demonstration", __doc__)
    parser.add_argument("--robot", choices=ROBOT_NAMES, default="iiwa14", help="the robot")
    parser.add_argument("--kind", choices=KINDS, required=True, help="what is demonstrated")
    parser.add_argument(
        "--seed", type=seed_integer(), default=0, help="seed of the simulated operator"
    )
    parser.add_argument(
        "--out",
        type=output_file(".npz", what="demonstration file"),
        help="demonstration file (default per robot, kind)",
    )
    parser.add_argument(
        "--configurations",
        type=existing_file(".yaml", ".yml", what="configuration file"),
        help="configuration file (default per robot)",
    )
    parser.add_argument(
        "--sample-rate",
        type=finite_float(MIN_SAMPLE_RATE, unit="Hz"),
        default=DEFAULT_SAMPLE_RATE,
        help="recording rate (Hz), at least 100",
    )
    parser.add_argument(
        "--interactive", action="store_true", help="teach by dragging the arm in the viewer"
    )
    return parser


def run(args: argparse.Namespace) -> None:
    """Record as the parsed arguments say.

    Raises:
        CommandFailedError: a failed recording or a rejected file.
    """
    out = args.out or check_value(
        "--out",
        output_file(".npz", what="demonstration file"),
        str(default_out(args.robot, args.kind)),
    )
    env = IiwaBlockAssemblyEnv(robot=args.robot)
    try:
        configurations = load_configurations(env.scene, args.configurations)
        start = START_CONFIGURATIONS[args.kind]
        if start not in configurations:
            raise CommandFailedError(f"the configuration file of {args.robot} lacks {start!r}")
        env.reset(seed=args.seed)
        if args.interactive:
            demonstration = teach_interactive(
                env, configurations[start], out, sample_rate=args.sample_rate
            )
            if demonstration is None:
                print("nothing recorded")
            return
        result = demonstrate(
            args.kind, env, configurations, args.seed, sample_rate=args.sample_rate
        )
    except (DemonstratorError, TeachingError, NoDisplayError) as exc:
        raise CommandFailedError(str(exc)) from exc
    finally:
        env.close()
    result.demonstration.save(out)
    print(f"wrote {args.kind!r} demonstration of {args.robot} to {out}")
    print(f"  {summary(result.demonstration)}")
    print(f"  peak hand force {result.peak_force:.1f} N, torque {result.peak_torque:.2f} N·m")


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (see the module docstring)."""
    return run_main(_main, argv, failures=(OSError,))


def _main(argv: list[str] | None) -> None:
    """Parse the command line and record."""
    run(_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
