"""Store a named joint configuration of the arm in the robot's configuration file.

Interactive (the default when a display exists)::

    python -m scripts.store_configuration NAME [--damping D]

The MuJoCo viewer opens framed on the arm and the work cell, the arm in gravity-compensation
mode (τ = g(q) + C(q, q̇) q̇ − d q̇, from Pinocchio, d = ``--damping`` N·m·s/rad), starting at
NAME's stored value if there is one, else at ``HOME_Q``. Viewer keys (also shown in the window)::

    Enter (or keypad Enter)          store the current joints under NAME (again: overwrite)
    double-click a link              select it
    Ctrl + right mouse drag          pull the selected link (Ctrl + left drag twists it)
    left / right drag, scroll        orbit / pan / zoom the view
    Tab / Shift + Tab                show the viewer's left / right panel
    close the window, or Ctrl + Q    quit

The bottom left corner of the window shows that gravity compensation is on and what Enter did
(``stored NAME at HH:MM:SS``, or why not: in collision, outside the joint limits); the terminal
prints the stored joints (rad) and TCP pose. A configuration taught this way is reachable with
``python -m scripts.move_to NAME``.

Headless::

    python -m scripts.store_configuration NAME --joints Q1 ... Q7        # rad
    python -m scripts.store_configuration NAME --tcp-pose X Y Z QW QX QY QZ  # m, world frame
    python -m scripts.store_configuration NAME --preset home|grasp|assembly
    python -m scripts.store_configuration --list
    python -m scripts.store_configuration --remove NAME

Options: ``--robot iiwa14|iiwa7`` (default iiwa14), ``--file PATH`` (default
``configs/configurations/<robot>.yaml``), ``--allow-collision`` (store a configuration that
collides with the work cell at its start layout; refused otherwise). ``--tcp-pose`` solves the
TCP pose by inverse kinematics (:meth:`skills.planning.IKSolver.solve_pose`, seeded from and
pulled toward ``HOME_Q``). NAME defaults to the preset's name with ``--preset``.

Presets, computed on the work cell with ``block_seed`` 0 and the default layout
(:class:`hybrid_env.scene.SceneConfig`: feeder at (0, -0.6) m with yaw -1.0 rad, assembly
site at (0, 0.6) m with yaw 0):

- ``home``: :data:`hybrid_env.scene.HOME_Q`;
- ``grasp``: gripper pointing down, TCP 0.10 m above the grasp pose of the block lying in the
  feeder (:func:`hybrid_env.collision.grasp_tcp_in_block`), with that block's grasp yaw;
- ``assembly``: likewise 0.10 m above block 0's grasp pose in its slot.

Each preset must keep 0.02 m from the work cell (gripper closed and fully open). The committed
files ``configs/configurations/iiwa14.yaml`` and ``iiwa7.yaml`` are reproduced by::

    for robot in iiwa14 iiwa7; do for name in home grasp assembly; do
        python -m scripts.store_configuration --robot $robot --preset $name
    done; done

Exit status: 0 on success, 1 when a value or the file's contents are rejected (the file is then
untouched), 2 for a usage error or a rejected argument (a joint value that is not a finite
number, a ``--file`` that cannot be written, or that does not exist for ``--list`` and
``--remove``: all checked before anything runs).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from hybrid_env.collision import JointInputError, WorkCellChecker
from hybrid_env.display import display_available
from hybrid_env.grasping import grasp_tcp_in_block
from hybrid_env.resources import config_path
from hybrid_env.robot import ARM_JOINTS, ROBOT_NAMES
from hybrid_env.scene import HOME_Q, Scene, build_scene
from hybrid_env.viewer import DeskViewer, FramePacer, KeyBinding
from skills.arguments import check_value, finite_float
from skills.cli import CommandFailedError, make_parser, run_main
from skills.configurations import ConfigurationError, ConfigurationStore
from skills.errors import FileFormatError
from skills.file_arguments import existing_file, output_file
from skills.planning import IKSolver

CONFIG_DIR = config_path("configurations")
PRESETS: tuple[str, ...] = ("home", "grasp", "assembly")
PRESET_HEIGHT = 0.10
"""Height (m) of the ``grasp`` and ``assembly`` TCP above the block's grasp pose."""
PRESET_MARGIN = 0.02
"""Clearance (m) from the work cell that every preset must keep."""
STORE_KEYS: tuple[int, ...] = (257, 335)
"""GLFW key codes of Enter and keypad Enter, which store the configuration in the viewer (the
letter keys already toggle the viewer's rendering flags)."""
DEFAULT_DAMPING = 3.0
"""Joint damping (N·m·s/rad) added by gravity-compensation mode to the model's own."""
CONFIG_SUFFIXES: tuple[str, ...] = (".yaml", ".yml")
"""Accepted suffixes of a configuration file."""
FRAME_STEPS = 16
"""Physics steps per viewer frame (16 ms of simulated time, shown in real time)."""


def default_file(robot: str) -> Path:
    """The configuration file of ``robot``: ``configs/configurations/<robot>.yaml``."""
    return CONFIG_DIR / f"{robot}.yaml"


def open_store(scene: Scene, path: Path) -> ConfigurationStore:
    """The configuration store of the scene's robot in ``path``."""
    limits = scene.robot.limits
    try:
        return ConfigurationStore(path, scene.robot.name, ARM_JOINTS, limits.lower, limits.upper)
    except (ConfigurationError, FileFormatError) as exc:
        raise CommandFailedError(str(exc)) from exc


def solve_tcp_pose(scene: Scene, position: np.ndarray, quaternion: np.ndarray) -> np.ndarray:
    """Joint positions (rad) that put the TCP at a world pose, seeded from ``HOME_Q``.

    Args:
        scene: the work cell (its robot model is in the world frame).
        position: TCP position (m, world).
        quaternion: TCP orientation (w, x, y, z).

    Raises:
        CommandFailedError: the IK did not converge (out of reach or blocked by joint limits) or the
            target is not a finite pose.
    """
    solver = IKSolver(scene.robot.model, scene.robot.tcp_frame, rest=HOME_Q)
    try:
        result = solver.solve_pose(position, quaternion, HOME_Q)
    except ValueError as exc:
        raise CommandFailedError(f"invalid TCP pose: {exc}") from exc
    if not result.success:
        raise CommandFailedError(
            f"no configuration reaches the TCP pose {list(position)}, {list(quaternion)}: "
            f"{result.reason}"
        )
    return result.q


def preset_tcp_pose(scene: Scene, name: str) -> tuple[np.ndarray, np.ndarray]:
    """World TCP pose of the ``grasp`` or ``assembly`` preset: position (m), quaternion (wxyz)."""
    block_pose = scene.feeder_pose(0) if name == "grasp" else scene.target_pose(0)
    offset, rotation = grasp_tcp_in_block(scene, 0)
    position, quaternion = np.empty(3), np.empty(4)
    mujoco.mju_mulPose(position, quaternion, block_pose[0], block_pose[1], offset, rotation)
    position[2] += PRESET_HEIGHT
    return position, quaternion


def preset_configuration(scene: Scene, name: str) -> np.ndarray:
    """Joint positions (rad) of preset ``name`` (see the module docstring).

    Raises:
        CommandFailedError: the IK failed or the configuration lacks :data:`PRESET_MARGIN` from the
            work cell with the gripper closed or open.
    """
    q = HOME_Q.copy() if name == "home" else solve_tcp_pose(scene, *preset_tcp_pose(scene, name))
    checker = WorkCellChecker(scene)
    finger_range = scene.model.jnt_range[scene.model.dof_jntid[scene.finger_dof]]
    for opening in finger_range:
        checker.set_finger_opening(float(opening))
        contacts = checker.contacts(q, margin=PRESET_MARGIN)
        if contacts:
            pairs = "; ".join(str(contact) for contact in contacts)
            raise CommandFailedError(
                f"preset {name!r} lacks {PRESET_MARGIN} m clearance with the finger at "
                f"{opening} m: {pairs}"
            )
    return q


def store(
    scene: Scene, configurations: ConfigurationStore, name: str, q: np.ndarray, *, force: bool
) -> None:
    """Store ``q`` under ``name`` after checking it against the work cell; print what was stored.

    Raises:
        CommandFailedError: an invalid name or value, or ``q`` in collision without ``force``.
    """
    try:
        contacts = WorkCellChecker(scene).contacts(q)
    except JointInputError as exc:
        raise CommandFailedError(str(exc)) from exc
    if contacts and not force:
        pairs = "; ".join(str(contact) for contact in contacts)
        raise CommandFailedError(
            f"configuration {name!r} collides with the work cell ({pairs}); "
            "use --allow-collision to store it anyway"
        )
    try:
        entry = configurations.store(name, q)
    except (ConfigurationError, FileFormatError) as exc:
        raise CommandFailedError(str(exc)) from exc
    position, quaternion = scene.robot.tcp_pose(entry.joints)
    print(f"stored {name!r} in {configurations.path}")
    print(f"  joints (rad): {_format(entry.joints)}")
    print(f"  TCP position (m): {_format(position)}, quaternion (wxyz): {_format(quaternion)}")


def _format(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.6f}" for v in values) + "]"


class GravityCompensation:
    """Joint torques that let the arm float: ``τ = g(q) + C(q, q̇) q̇ − d q̇`` (N·m).

    Computed with the scene's Pinocchio model (which carries the closed gripper), so the arm
    holds any pose and follows a push, slowed only by the damping.

    Args:
        scene: the work cell.
        damping: joint damping ``d`` (N·m·s/rad) added to the model's own.
    """

    def __init__(self, scene: Scene, damping: float = DEFAULT_DAMPING) -> None:
        self._model = scene.robot.model
        self._data = self._model.createData()
        self._damping = float(damping)

    def torque(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Torques (N·m) at joint positions ``q`` (rad) and velocities ``qd`` (rad/s)."""
        bias = pin.nonLinearEffects(self._model, self._data, q, qd)
        return bias - self._damping * qd


def store_pressed(
    scene: Scene, configurations: ConfigurationStore, name: str, q: np.ndarray, *, force: bool
) -> str:
    """What Enter does in the viewer: store ``q`` (rad) under ``name`` as :func:`store` does.

    Returns:
        The state line the viewer shows: when ``name`` was stored, or why it was not (also
        printed on stderr).
    """
    try:
        store(scene, configurations, name, q, force=force)
    except CommandFailedError as exc:
        print(f"not stored: {exc}", file=sys.stderr)
        return f"not stored: {exc}"
    return f"stored {name!r} at {time.strftime('%H:%M:%S')} in {configurations.path.name}"


def interactive(
    scene: Scene,
    configurations: ConfigurationStore,
    name: str,
    *,
    force: bool,
    damping: float,
) -> None:
    """Open the viewer with the arm in gravity-compensation mode; Enter stores the joints.

    The window frames the work cell and shows the keys and the state (gravity compensation,
    what was stored); it returns once the window is closed (or Quit), the viewer shut down.
    """
    model = scene.model
    data = mujoco.MjData(model)
    known = name in configurations
    start = configurations.get(name) if known else HOME_Q
    stored = f"{name!r} is stored: the arm starts there" if known else f"{name!r} is not stored"
    scene.reset(data, start)
    compensation = GravityCompensation(scene, damping)
    gravity = f"gravity compensation: on (damping {damping:g} N m s/rad)"
    bindings = [KeyBinding(STORE_KEYS, "Enter", f"store the joints as {name!r}")]
    print(f"drag the arm (double-click a link, Ctrl + right mouse); Enter stores {name!r}")
    pacer = FramePacer(FRAME_STEPS * model.opt.timestep)
    title = f"store_configuration {name}"
    with DeskViewer(model, data, title=title, bindings=bindings, drag=True) as viewer:
        viewer.show(gravity, stored)
        while viewer.is_running():
            with viewer.lock():
                for _ in range(FRAME_STEPS):
                    q, qd = data.qpos[scene.arm_qpos], data.qvel[scene.arm_dof]
                    data.ctrl[scene.arm_actuators] = compensation.torque(q, qd)
                    mujoco.mj_step(model, data)
                q = data.qpos[scene.arm_qpos].copy()
            for _ in viewer.pressed():
                viewer.show(gravity, store_pressed(scene, configurations, name, q, force=force))
            viewer.sync()
            pacer.wait()


def _parser() -> argparse.ArgumentParser:
    parser = make_parser("scripts.store_configuration", __doc__)
    parser.add_argument("name", nargs="?", help="the configuration's name (a Python identifier)")
    parser.add_argument("--robot", choices=ROBOT_NAMES, default="iiwa14", help="the robot")
    parser.add_argument("--file", type=Path, help="configuration file (default per robot)")
    source = parser.add_mutually_exclusive_group()
    source.add_argument(
        "--joints",
        type=finite_float(unit="rad"),
        nargs=7,
        metavar="Q",
        help="joint positions (rad)",
    )
    source.add_argument(
        "--tcp-pose",
        type=finite_float(),
        nargs=7,
        metavar=("X", "Y", "Z", "QW", "QX", "QY", "QZ"),
        help="TCP pose in the world frame: position (m), quaternion (w, x, y, z)",
    )
    source.add_argument("--preset", choices=PRESETS, help="a configuration computed from the cell")
    source.add_argument("--list", action="store_true", help="list the stored configurations")
    source.add_argument("--remove", metavar="NAME", help="remove a stored configuration")
    parser.add_argument(
        "--allow-collision", action="store_true", help="store a configuration in collision"
    )
    parser.add_argument(
        "--damping",
        type=finite_float(0.0, unit="N·m·s/rad"),
        default=DEFAULT_DAMPING,
        help="joint damping (N·m·s/rad) of the interactive gravity-compensation mode",
    )
    return parser


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    """Carry out the parsed command.

    Raises:
        CommandFailedError: a rejected value or file.
    """
    path = args.file or default_file(args.robot)
    if args.list or args.remove is not None:
        check_value("--file", existing_file(*CONFIG_SUFFIXES, what="configuration file"), str(path))
    else:
        check_value("--file", output_file(*CONFIG_SUFFIXES, what="configuration file"), str(path))
    scene = build_scene(robot=args.robot, n_blocks=1, block_seed=0)
    configurations = open_store(scene, path)
    if args.list:
        for name in configurations.names():
            entry = configurations.entry(name)
            print(f"{name}: {_format(entry.joints)}  (stored {entry.stored_at.isoformat()})")
        return
    if args.remove is not None:
        try:
            configurations.remove(args.remove)
        except (ConfigurationError, FileFormatError) as exc:
            raise CommandFailedError(str(exc)) from exc
        print(f"removed {args.remove!r} from {configurations.path}")
        return
    name = args.name or args.preset
    if name is None:
        parser.error("NAME is required (except with --list, --remove or --preset)")
    if args.joints is not None:
        q = np.array(args.joints)
    elif args.tcp_pose is not None:
        q = solve_tcp_pose(scene, np.array(args.tcp_pose[:3]), np.array(args.tcp_pose[3:]))
    elif args.preset is not None:
        q = preset_configuration(scene, args.preset)
    elif display_available():
        interactive(scene, configurations, name, force=args.allow_collision, damping=args.damping)
        return
    else:
        parser.error("no display for the interactive mode: give --joints, --tcp-pose or --preset")
    store(scene, configurations, name, q, force=args.allow_collision)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (see the module docstring)."""
    return run_main(_main, argv)


def _main(argv: list[str] | None) -> None:
    """Parse the command line and carry it out."""
    parser = _parser()
    run(parser.parse_args(argv), parser)


if __name__ == "__main__":
    sys.exit(main())
