"""Train a Cartesian DMP from a recorded demonstration and report how well it reproduces it.

::

    python -m scripts.train_dmp --robot iiwa14 --kind grasp
    python -m scripts.train_dmp --demonstration DEMO.npz --out DMP.npz --n-basis 15

The demonstration (default ``configs/demonstrations/<robot>/<kind>.npz``) is resampled at
``--dt`` (default 1 ms, the control period the fine option integrates the DMP at) and fitted
with ``--n-basis`` basis functions per dimension (:meth:`skills.dmp.CartesianDMP.fit`, after a
zero-phase Butterworth low-pass at ``--cutoff-hz``, default 10 Hz, which keeps a sensor's noise
from winding up the forcing term; ``--cutoff-hz none`` fits the samples unfiltered); the DMP is
written atomically to ``--out`` (default
``configs/dmps/<robot>/<kind>.npz``). The script then rolls the DMP out open loop from the
demonstrated start to the demonstrated goal over the demonstrated duration and prints the
reproduction error against the recorded samples: position (mm) and orientation (degrees), mean
and maximum, and the position error at the samples where the gripper command changes (where a
DMP-only executor opens or closes the gripper).

The committed DMPs were fitted unfiltered (the simulated teach-in records the TCP at 100 Hz
without sensor noise; the filter came later) and are reproduced by::

    for robot in iiwa14 iiwa7; do
        for kind in grasp place; do
            python -m scripts.train_dmp --robot $robot --kind $kind --cutoff-hz none
        done
        python -m scripts.train_dmp --robot $robot --kind assembly --n-basis 150 --end-hold 6 \
            --cutoff-hz none
    done

Refitted with the default filter, the grasp and place DMPs' rollouts (both robots) stay within
0.6 mm and 0.5° of the committed ones over ``τ`` and swing less after it: the recordings end with
the hand's tremor still moving the TCP, which the unfiltered DMPs carry past ``τ`` (up to
5-8 mm and 2-7° from the demonstrated goal, against at most 2.3 mm and 0.8° filtered).

Exit status: 0 on success, 1 when the fit fails or the DMP file cannot be written, 2 for a
usage error or a rejected argument (a missing or unreadable demonstration, a DMP path that
cannot be written, a value out of range: all checked before anything runs).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass

import numpy as np

from hybrid_env.resources import config_path
from hybrid_env.robot import ROBOT_NAMES
from hybrid_env.teaching import KINDS
from skills import spatial as quat
from skills.arguments import check_value, finite_float, integer
from skills.cli import CommandFailedError, make_parser, run_main
from skills.demonstrations import Demonstration
from skills.dmp import CartesianDMP, DMPError
from skills.dmp.fit import DEFAULT_CUTOFF_HZ
from skills.file_arguments import existing_file, loadable, output_file

DEMONSTRATION_DIR = config_path("demonstrations")
DMP_DIR = config_path("dmps")
DEFAULT_N_BASIS = 15
DEFAULT_DT = 1e-3
"""Resampling step (s) of the fit: the 1 kHz control period at which the DMP is executed."""
DEMONSTRATION_FILE = loadable(
    existing_file(".npz", what="demonstration file"), Demonstration.load, "demonstration file"
)
"""The ``type=`` of the demonstration: an npz file that loads as a demonstration."""
DMP_FILE = output_file(".npz", what="DMP file")
"""The ``type=`` of the DMP file to write."""


@dataclass(frozen=True)
class ReproductionError:
    """How far an open-loop rollout of a DMP is from the demonstration it was fitted to.

    Attributes:
        position_mean, position_max: TCP position error (m) over the samples.
        orientation_mean, orientation_max: TCP orientation error (rad) over the samples.
        at_gripper_events: position error (m) at each sample where the gripper command changes.
    """

    position_mean: float
    position_max: float
    orientation_mean: float
    orientation_max: float
    at_gripper_events: tuple[float, ...]


def reproduction_error(
    dmp: CartesianDMP, demonstration: Demonstration, dt: float = DEFAULT_DT
) -> ReproductionError:
    """Roll ``dmp`` out (step ``dt`` s, from its start to its goal over ``τ``) and compare it
    with every sample of ``demonstration`` (positions interpolated at the sample times)."""
    t, position, attitude = dmp.rollout(dt)
    samples = demonstration.t - demonstration.t[0]
    index = np.clip(np.rint(samples / dt).astype(int), 0, len(t) - 1)
    position_error = np.linalg.norm(position[index] - demonstration.position, axis=1)
    angle = quat.angle_between(attitude[index], demonstration.quaternion)
    events: tuple[float, ...] = ()
    if demonstration.gripper is not None:
        state = demonstration.gripper > 0.5
        changes = np.flatnonzero(state[1:] != state[:-1]) + 1
        events = tuple(float(position_error[i]) for i in changes)
    return ReproductionError(
        position_mean=float(position_error.mean()),
        position_max=float(position_error.max()),
        orientation_mean=float(angle.mean()),
        orientation_max=float(angle.max()),
        at_gripper_events=events,
    )


def cutoff(text: str) -> float | None:
    """The ``type=`` of ``--cutoff-hz``: a finite frequency > 0 (Hz), or ``none`` (no filter).

    Raises:
        argparse.ArgumentTypeError: for anything else, naming what is accepted.
    """
    if text.strip().lower() == "none":
        return None
    return finite_float(0.0, unit="Hz", low_open=True)(text)


def train(
    demonstration: Demonstration,
    n_basis: int = DEFAULT_N_BASIS,
    dt: float = DEFAULT_DT,
    cutoff_hz: float | None = DEFAULT_CUTOFF_HZ,
    end_hold: float = 0.0,
) -> CartesianDMP:
    """Fit a DMP to ``demonstration`` (resampled at ``dt`` s, low-passed at ``cutoff_hz`` Hz
    unless it is None, with ``end_hold`` s of its last pose at rest appended).

    Raises:
        CommandFailedError: the fit rejected an argument.
    """
    try:
        return CartesianDMP.fit(
            demonstration.t,
            demonstration.position,
            demonstration.quaternion,
            n_basis,
            dt=dt,
            cutoff_hz=cutoff_hz,
            end_hold=end_hold,
        )
    except DMPError as exc:
        raise CommandFailedError(f"fit failed: {exc}") from exc


def _parser() -> argparse.ArgumentParser:
    parser = make_parser("scripts.train_dmp", __doc__)
    parser.add_argument("--robot", choices=ROBOT_NAMES, default="iiwa14", help="the robot")
    parser.add_argument("--kind", choices=KINDS, help="the skill; sets the default file names")
    parser.add_argument("--demonstration", type=DEMONSTRATION_FILE, help="demonstration file (npz)")
    parser.add_argument("--out", type=DMP_FILE, help="DMP file to write (npz)")
    parser.add_argument(
        "--n-basis",
        type=integer(1),
        default=DEFAULT_N_BASIS,
        help="basis functions per dimension",
    )
    parser.add_argument(
        "--dt",
        type=finite_float(0.0, unit="s", low_open=True),
        default=DEFAULT_DT,
        help="resampling step (s)",
    )
    parser.add_argument(
        "--cutoff-hz",
        type=cutoff,
        default=DEFAULT_CUTOFF_HZ,
        help=f"low-pass cut-off (Hz) or 'none'; default {DEFAULT_CUTOFF_HZ:g}",
    )
    parser.add_argument(
        "--end-hold",
        type=finite_float(0.0, unit="s"),
        default=0.0,
        help="seconds of the last pose at rest appended before the fit",
    )
    return parser


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    """Train as the parsed arguments say.

    Raises:
        CommandFailedError: a missing or rejected file or a failed fit.
    """
    if args.kind is None and (args.demonstration is None or args.out is None):
        parser.error("give --kind, or both --demonstration and --out")
    source = args.demonstration or check_value(
        "--demonstration",
        DEMONSTRATION_FILE,
        str(DEMONSTRATION_DIR / args.robot / f"{args.kind}.npz"),
    )
    out = args.out or check_value("--out", DMP_FILE, str(DMP_DIR / args.robot / f"{args.kind}.npz"))
    demonstration = Demonstration.load(source)
    dmp = train(demonstration, args.n_basis, args.dt, args.cutoff_hz, args.end_hold)
    dmp.save(out)
    error = reproduction_error(dmp, demonstration, args.dt)
    print(f"wrote DMP ({dmp.n_basis} basis functions, tau {dmp.tau:.2f} s) to {out}")
    print(
        f"  demonstration {source}: {demonstration.duration:.2f} s, "
        f"{demonstration.path_length:.3f} m, {len(demonstration)} samples"
    )
    print(
        f"  reproduction error: position mean {error.position_mean * 1e3:.2f} mm, "
        f"max {error.position_max * 1e3:.2f} mm; orientation mean "
        f"{np.degrees(error.orientation_mean):.2f} deg, "
        f"max {np.degrees(error.orientation_max):.2f} deg"
    )
    if error.at_gripper_events:
        at = ", ".join(f"{e * 1e3:.2f}" for e in error.at_gripper_events)
        print(f"  position error at the gripper events (mm): {at}")


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (see the module docstring)."""
    return run_main(_main, argv, failures=(OSError,))


def _main(argv: list[str] | None) -> None:
    """Parse the command line and train."""
    parser = _parser()
    run(parser.parse_args(argv), parser)


if __name__ == "__main__":
    sys.exit(main())
