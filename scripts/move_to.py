"""Plan a reach to a stored, named joint configuration and execute it in the simulator.

The published planning node: given the name of a stored configuration it plans a collision-free
joint path from the arm's current configuration to it in the work cell
(:class:`hybrid_env.collision.WorkCellChecker`, :class:`skills.planning.JointSpacePlanner`,
RRTConnect with a 0.015 m planning margin and a dense re-check) and executes the timed path
through the Cartesian impedance controller (:func:`hybrid_env.reach.follow_trajectory`)::

    python -m scripts.move_to [NAME] [--robot iiwa14|iiwa7] [--file PATH] [--start NAME|home]
                              [--viewer | --video PATH.mp4] [--seed N]

Without NAME the valid names are listed and one is read from stdin (asked again while it is
unknown). ``--file`` defaults to ``configs/configurations/<robot>.yaml``; ``--start`` names the
stored configuration the arm rests at before the reach (default ``home``: the stored one, else
:data:`hybrid_env.scene.HOME_Q`). ``--video`` renders the execution headless from the
``front`` camera at :data:`VIDEO_FPS` frames per second into an mp4 file, written atomically.
``--seed`` (an integer) seeds the episode and OMPL's sampler (OMPL can be seeded once per
process).

After the path the joint impedance controller holds the goal configuration (``hold="joint"``):
the reach has succeeded once every joint is within 0.01 rad of the goal and slower than
0.05 rad/s, within 2 s of the path's end. The Cartesian controller alone holds the redundant
elbow too weakly for that near a stretched elbow, where a configuration taught by dragging the
arm (``scripts.store_configuration``) often lies.

``--viewer`` (needs a display) shows the execution in real time in the MuJoCo viewer, framed on
the arm and the work cell; the window shows the route and then the outcome, and the arm keeps
holding the goal until the window is closed. Viewer keys (also shown in the window)::

    left / right drag, scroll        orbit / pan / zoom the view
    Tab / Shift + Tab                show the viewer's left / right panel
    close the window, or Ctrl + Q    quit (during the reach: it finishes headless)

Printed: the plan's status and reason, the stage timings (ms, wall clock), the trajectory's
duration (s), the execution outcome, the peak joint speed as a fraction of the velocity limits
and the final joint error (rad).

Exit status: 0 when the plan succeeded and the arm settled at the goal, 1 when a name or the
file's contents are rejected, the plan fails (its status and reason are printed) or the
execution fails, 2 for a usage error or a rejected argument (a missing file, a seed out of
range, a video path that cannot be written: all checked before anything runs).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TextIO

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium
import imageio.v2 as imageio
import mujoco
import numpy as np

from hybrid_env.collision import WorkCellChecker
from hybrid_env.display import NoDisplayError, require_display
from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
from hybrid_env.reach import ReachOutcome, TrajectoryFollower
from hybrid_env.resources import config_path
from hybrid_env.robot import ARM_JOINTS, ROBOT_NAMES
from hybrid_env.scene import HOME_Q
from hybrid_env.teaching import start_at
from hybrid_env.viewer import QUIT_KEYS, DeskViewer, FramePacer
from skills.arguments import seed_integer
from skills.cli import CommandFailedError, make_parser, run_main
from skills.configurations import ConfigurationError, ConfigurationStore
from skills.errors import FileFormatError
from skills.file_arguments import existing_file, output_file
from skills.planning import JointSpacePlanner, PlannerSettings, PlanResult, TimedPath, seed_ompl

CONFIG_DIR = config_path("configurations")
ENV_ID = "hybrid_env/IiwaBlockAssembly-v0"
PLANNER_SETTINGS = PlannerSettings(planning_margin=0.015, time_limit=2.0)
"""The planning query: RRTConnect, 0.015 m clearance while searching, 2 s time-out, half the
joint velocity limits and 2 rad/s² in the time parameterisation."""
VIDEO_FPS = 30
"""Frame rate (Hz) of the rendered video."""
VIDEO_SIZE = (640, 480)
"""Width and height (pixels) of the rendered video."""
VIEWER_FPS = 60
"""Rate (Hz) at which the viewer is refreshed, in real time."""
CONFIG_SUFFIXES: tuple[str, ...] = (".yaml", ".yml")
"""Accepted suffixes of a configuration file."""

FrameCallback = Callable[[], None]


def default_file(robot: str) -> Path:
    """The configuration file of ``robot``: ``configs/configurations/<robot>.yaml``."""
    return CONFIG_DIR / f"{robot}.yaml"


def make_env(robot: str, seed: int | None) -> IiwaBlockAssemblyEnv:
    """The low-level assembly env of ``robot``, reset with ``seed``."""
    env = gymnasium.make(ENV_ID, robot=robot).unwrapped
    assert isinstance(env, IiwaBlockAssemblyEnv)
    env.reset(seed=seed)
    return env


def open_store(env: IiwaBlockAssemblyEnv, path: Path) -> ConfigurationStore:
    """The configuration store of the env's robot in ``path``.

    Raises:
        CommandFailedError: the file is missing, invalid or for another robot.
    """
    robot = env.scene.robot
    if not path.is_file():
        raise CommandFailedError(f"no configuration file {path}")
    try:
        return ConfigurationStore(
            path, robot.name, ARM_JOINTS, robot.limits.lower, robot.limits.upper
        )
    except (ConfigurationError, FileFormatError) as exc:
        raise CommandFailedError(str(exc)) from exc


def valid_names(store: ConfigurationStore) -> str:
    """The stored names, comma-separated."""
    return ", ".join(store.names())


def ask_name(store: ConfigurationStore, stdin: TextIO) -> str:
    """Read a stored configuration's name from ``stdin``, asking again while it is unknown.

    Raises:
        CommandFailedError: ``stdin`` ended before a valid name was given.
    """
    print(f"configurations: {valid_names(store)}")
    while True:
        print("move to: ", end="", flush=True)
        line = stdin.readline()
        if not line:
            print()
            raise CommandFailedError("no configuration name given (end of input)")
        name = line.strip()
        if name in store:
            return name
        print(f"unknown configuration {name!r}; valid names: {valid_names(store)}")


def configuration(store: ConfigurationStore, name: str, what: str) -> np.ndarray:
    """Joint positions (rad) stored under ``name``.

    Raises:
        CommandFailedError: ``name`` is not stored.
    """
    if name not in store:
        raise CommandFailedError(
            f"unknown {what} configuration {name!r} in {store.path}; "
            f"valid names: {valid_names(store)}"
        )
    return store.get(name)


def start_configuration(store: ConfigurationStore, name: str) -> np.ndarray:
    """The start's joint positions (rad): ``name``'s, or ``HOME_Q`` for an unstored ``home``."""
    if name == "home" and name not in store:
        return HOME_Q.copy()
    return configuration(store, name, "start")


def plan(env: IiwaBlockAssemblyEnv, start: np.ndarray, goal: np.ndarray) -> PlanResult:
    """Plan from ``start`` to ``goal`` (rad) in the env's work cell with its current blocks."""
    checker = WorkCellChecker(env.scene)
    checker.sync(env.data)
    limits = env.scene.robot.limits
    with JointSpacePlanner(
        limits.lower, limits.upper, limits.velocity, checker, PLANNER_SETTINGS
    ) as planner:
        return planner.plan(start, goal)


def execute(
    env: IiwaBlockAssemblyEnv,
    trajectory: TimedPath,
    on_frame: FrameCallback | None = None,
    fps: float = VIDEO_FPS,
) -> ReachOutcome:
    """Follow ``trajectory`` through the impedance controller until the joints settle.

    Args:
        env: the env, its arm at rest at the trajectory's start.
        trajectory: the timed joint path.
        on_frame: called once at the start and then every ``1 / fps`` s of simulated time.
        fps: the frame rate (Hz) of ``on_frame``.
    """
    follower = TrajectoryFollower(env, trajectory, hold="joint")
    steps_per_frame = 1.0 / (fps * env.model.opt.timestep)
    if on_frame is not None:
        on_frame()
    steps, frame, outcome = 0, 0, None
    while outcome is None:
        frame += 1
        target = round(frame * steps_per_frame)
        outcome = follower.step(target - steps)
        steps = target
        if on_frame is not None:
            on_frame()
    return outcome


def write_video(env: IiwaBlockAssemblyEnv, trajectory: TimedPath, path: Path) -> ReachOutcome:
    """Execute ``trajectory`` while rendering the ``front`` camera into the mp4 file ``path``.

    The frames go to a temporary file in ``path``'s folder that replaces ``path`` once complete,
    so ``path`` never holds a partial video. Shadows are off: rendered in software, the shadow
    map would take three quarters of each frame's time.
    """
    width, height = VIDEO_SIZE
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, temporary = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".mp4", dir=path.parent)
    os.fchmod(fd, 0o666 & ~_umask())
    os.close(fd)
    try:
        with (
            mujoco.Renderer(env.model, height=height, width=width) as renderer,
            imageio.get_writer(temporary, format="FFMPEG", fps=VIDEO_FPS) as writer,
        ):
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False

            def record() -> None:
                renderer.update_scene(env.data, camera="front")
                writer.append_data(renderer.render())

            outcome = execute(env, trajectory, record)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return outcome


def _umask() -> int:
    """The process's file-creation mask (read by setting and restoring it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextmanager
def viewer_frames(
    env: IiwaBlockAssemblyEnv, route: str
) -> Iterator[tuple[FrameCallback, DeskViewer]]:
    """Open the viewer on the work cell; yield a frame callback that syncs it in real time, and
    the viewer (to show the outcome).

    Closing the window during the reach lets it finish headless; after it, the controller keeps
    holding the goal until the window is closed.

    Args:
        env: the env, shown live.
        route: ``"START -> GOAL"``, shown in the overlay.
    """
    with DeskViewer(env.model, env.data, title=f"move_to {route}") as viewer:
        pacer = FramePacer(1.0 / VIEWER_FPS)

        def sync() -> None:
            if viewer.is_running():
                viewer.sync()
                pacer.wait()

        viewer.show(f"reaching {route}")
        yield sync, viewer
        steps = round(pacer.period / env.model.opt.timestep)
        while viewer.is_running():
            for _ in range(steps):
                env.physics_step()
            sync()


def run_execution(
    env: IiwaBlockAssemblyEnv, trajectory: TimedPath, args: argparse.Namespace, route: str
) -> ReachOutcome:
    """Execute the trajectory headless, into a video or in the viewer, as ``args`` ask, and
    print the outcome (in the viewer, also shown in the window before it is closed)."""
    if args.viewer:
        with viewer_frames(env, route) as (on_frame, viewer):
            outcome = execute(env, trajectory, on_frame, VIEWER_FPS)
            report_outcome(outcome)
            viewer.show(
                *outcome_lines(outcome), f"holding the goal; {' or '.join(QUIT_KEYS)} to quit"
            )
        return outcome
    if args.video is not None:
        outcome = write_video(env, trajectory, args.video)
        print(f"video: {args.video}")
    else:
        outcome = execute(env, trajectory)
    report_outcome(outcome)
    return outcome


def report_plan(result: PlanResult) -> None:
    """Print the plan's status, reason and stage timings (ms)."""
    print(f"plan: {result.status.value}: {result.reason}")
    timings = result.timings
    stages = {
        "planning": timings.planning,
        "simplification": timings.simplification,
        "time parameterisation": timings.time_parameterisation,
        "dense check": timings.dense_check,
        "total": timings.total,
    }
    print("  timings (ms): " + ", ".join(f"{k} {1e3 * v:.1f}" for k, v in stages.items()))
    if result.trajectory is not None:
        print(f"  trajectory: {result.trajectory.duration:.3f} s, {len(result.path)} waypoints")


def outcome_lines(outcome: ReachOutcome) -> list[str]:
    """How the execution ended, as lines: status and reason, duration (s), peak joint speed as a
    fraction of the velocity limits, final joint error (rad)."""
    status = "success" if outcome.success else "failure"
    return [
        f"execution: {status}: {outcome.reason}",
        f"  duration (simulated): {outcome.duration:.3f} s",
        f"  peak joint speed / velocity limit: {outcome.peak_velocity_ratio:.3f}",
        f"  final joint error: {outcome.final_joint_error:.5f} rad",
    ]


def report_outcome(outcome: ReachOutcome) -> None:
    """Print how the execution ended (:func:`outcome_lines`)."""
    print("\n".join(outcome_lines(outcome)))


def run(args: argparse.Namespace, stdin: TextIO) -> None:
    """Carry out the parsed command.

    Raises:
        CommandFailedError: a rejected name, file or option, a failed plan or a failed execution.
        NoDisplayError: ``--viewer`` where no window can be opened.
    """
    if args.viewer:
        require_display("--viewer", "use --video PATH.mp4")
    if args.seed is not None:
        seed_ompl(args.seed)
    env = make_env(args.robot, args.seed)
    try:
        store = open_store(env, args.file or default_file(args.robot))
        start = start_configuration(store, args.start)
        name = args.name if args.name is not None else ask_name(store, stdin)
        goal = configuration(store, name, "goal")
        start_at(env, start)
        route = f"{args.start} -> {name}"
        print(f"{args.robot}: {route}")
        result = plan(env, start, goal)
        report_plan(result)
        if result.trajectory is None:
            raise CommandFailedError(f"planning failed: {result.status.value}: {result.reason}")
        outcome = run_execution(env, result.trajectory, args, route)
        if not outcome.success:
            raise CommandFailedError(f"execution failed: {outcome.reason}")
    finally:
        env.close()


def _parser() -> argparse.ArgumentParser:
    parser = make_parser("scripts.move_to", __doc__)
    parser.add_argument("name", nargs="?", help="the goal configuration (asked for if omitted)")
    parser.add_argument("--robot", choices=ROBOT_NAMES, default="iiwa14", help="the robot")
    parser.add_argument(
        "--file",
        type=existing_file(*CONFIG_SUFFIXES, what="configuration file"),
        help="configuration file (default per robot)",
    )
    parser.add_argument("--start", default="home", help="start configuration")
    output = parser.add_mutually_exclusive_group()
    output.add_argument("--viewer", action="store_true", help="show the execution in the viewer")
    output.add_argument(
        "--video", type=output_file(".mp4"), metavar="PATH.mp4", help="render it to an mp4"
    )
    parser.add_argument(
        "--seed", type=seed_integer(), help="seed of the episode and of OMPL's sampler"
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (see the module docstring)."""
    return run_main(_main, argv, failures=(NoDisplayError,))


def _main(argv: list[str] | None) -> None:
    """Parse the command line and carry it out."""
    run(_parser().parse_args(argv), sys.stdin)


if __name__ == "__main__":
    sys.exit(main())
