"""The project's main job: the hybrid assembly, headless.

Runs the hybrid strategy (reach by planning, grasp and place by DMPs, sequenced by the behaviour
tree) on the default work cell with position-only perception and the feeder and assembly site
moved by a seeded offset, and writes to ``--out``:

- ``assembly.mp4``: the run from the front camera;
- ``tcp_trajectory.png``: the 3-D TCP path, planned segments red, DMP segments yellow (Fig. 12);
- ``assembly_summary.json``: outcome, errors, times, the tree's leaf log;
- ``scene_front.png``, ``scene_top.png``, ``model_summary.json``: the work cell at rest.

It prints a success summary. Usage::

    python -m scripts.run_assembly [--robot iiwa14] [--robot-model ideal] [--strategy hybrid]
        [--perception position_only] [--offset 0.16] [--blocks 1] [--seed 0] [--episodes 1]
        [--no-video] [--out outputs]

``--robot-model realistic`` runs a simulated robot its controller does not know exactly (joint
friction, encoder and torque-sensor noise, one cycle of latency, an unknown payload; see
:mod:`hybrid_env.robot_model`).

``--blocks 3`` builds a patch of three blocks, one tree run per block (use ``--offset 0.08``: a
±16 cm offset can put the patch's outer slots beyond the arm's reach).
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import imageio.v2 as imageio
import imageio.v3 as iio
import mujoco
import numpy as np

from hybrid_env.perception import PERCEPTION_MODES
from hybrid_env.plots import plot_trajectory
from hybrid_env.robot import ROBOT_NAMES
from hybrid_env.robot_model import ROBOT_MODELS
from hybrid_env.scene import Scene, build_scene
from hybrid_env.scene.contacts import forces_text
from hybrid_env.strategies import STRATEGIES, EpisodeResult, run_episode
from skills.arguments import finite_float, integer, seed_integer
from skills.cli import make_parser, run_main, write_output
from skills.file_arguments import output_folder
from skills.fileio import atomic_write, atomic_write_text

VIDEO_FPS = 20
MAX_BLOCKS = 4
"""The most blocks a patch has."""
MIN_IMAGE_SIZE = 16
"""The smallest image width and height (pixels)."""


def render(scene: Scene, camera: str, width: int, height: int) -> np.ndarray:
    """An (height, width, 3) uint8 image of the scene at rest from ``camera``."""
    data = mujoco.MjData(scene.model)
    scene.reset(data)
    with mujoco.Renderer(scene.model, height=height, width=width) as renderer:
        renderer.update_scene(data, camera=camera)
        return renderer.render()


def summary(scene: Scene) -> dict[str, object]:
    """Model facts: sizes, robot limits and masses, blocks and their target poses."""
    model = scene.model
    limits = scene.robot.limits
    robot_bodies = np.unique(model.geom_bodyid[scene.robot_geoms])
    blocks = []
    for k in range(scene.n_blocks):
        block = scene.patch.blocks[scene.patch.targets[k]]
        position, quat = scene.target_pose(k)
        blocks.append(
            {
                "name": f"block_{k}",
                "cell": block.index,
                "mass_kg": round(float(model.body_mass[scene.block_bodies[k]]), 4),
                "across_m": round(block.diameter, 4),
                "grasp_width_m": round(block.grasp_width, 4),
                "target_position_m": np.round(position, 4).tolist(),
                "target_quat_wxyz": np.round(quat, 4).tolist(),
            }
        )
    return {
        "robot": scene.robot.name,
        "timestep_s": model.opt.timestep,
        "integrator": "implicitfast",
        "nq": model.nq,
        "nv": model.nv,
        "nu": model.nu,
        "nbody": model.nbody,
        "ngeom": model.ngeom,
        "robot_mass_kg": round(float(model.body_mass[robot_bodies].sum()), 3),
        "joint_limits_rad": np.round(np.column_stack([limits.lower, limits.upper]), 4).tolist(),
        "velocity_limits_rad_s": np.round(limits.velocity, 4).tolist(),
        "torque_limits_nm": limits.torque.tolist(),
        "blocks": blocks,
    }


class VideoRecorder:
    """Renders frames at :data:`VIDEO_FPS` of simulated time into an MP4 written atomically."""

    def __init__(self, path: Path, width: int, height: int) -> None:
        self.path = path
        self.width, self.height = width, height
        self._renderer: mujoco.Renderer | None = None
        self._frames: list[np.ndarray] = []
        self._next = 0.0

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Add a frame if 1/fps of simulated time has passed since the last one."""
        if data.time + 1e-9 < self._next:
            return
        if self._renderer is None:
            self._renderer = mujoco.Renderer(model, height=self.height, width=self.width)
        self._renderer.update_scene(data, camera="front")
        self._frames.append(self._renderer.render())
        self._next = data.time + 1.0 / VIDEO_FPS

    def close(self) -> int:
        """Write the video; returns the number of frames."""
        if self._renderer is not None:
            self._renderer.close()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=self.path.parent) as folder:
            temporary = Path(folder) / self.path.name
            with imageio.get_writer(temporary, fps=VIDEO_FPS, macro_block_size=8) as writer:
                for frame in self._frames:
                    writer.append_data(frame)
            os.replace(temporary, self.path)
        return len(self._frames)


def episode_summary(result: EpisodeResult) -> dict[str, object]:
    """The JSON record of one episode."""
    return {
        "strategy": result.strategy,
        "robot": result.robot,
        "robot_model": result.robot_model,
        "perception": result.perception,
        "seed": result.seed,
        "success": result.success,
        "blocks": result.n_blocks,
        "blocks_placed": result.blocks_placed,
        "position_error_mm": round(result.position_error * 1e3, 3),
        "orientation_error_deg": round(float(np.degrees(result.orientation_error)), 3),
        "simulated_time_s": round(result.duration, 3),
        "compute_time_s": round(result.compute_time, 3),
        **{f"{key}_n": round(value, 2) for key, value in result.peak_forces.items()},
        "tree": {
            "status": result.run.status,
            "ticks": result.run.ticks,
            "reason": result.run.reason,
        },
        "leaves": [
            {"leaf": r.leaf, "status": r.status, "reason": r.reason, "tick": r.tick}
            for r in result.run.log
        ],
    }


def main(argv: list[str] | None = None) -> int:
    """Run the assembly, write the outputs, print the summary; 0 if every episode succeeded."""
    return run_main(_main, argv)


def _main(argv: list[str] | None) -> int:
    """Parse the command line and run the episodes; 0 if every one succeeded, else 1."""
    parser = make_parser("scripts.run_assembly", __doc__)
    parser.add_argument("--robot", choices=ROBOT_NAMES, default="iiwa14", help="the robot")
    parser.add_argument(
        "--robot-model",
        choices=ROBOT_MODELS,
        default="ideal",
        help="the simulated robot: its controller's model, or one with friction, noise, latency",
    )
    parser.add_argument("--strategy", choices=STRATEGIES, default="hybrid", help="the strategy")
    parser.add_argument(
        "--perception", choices=PERCEPTION_MODES, default="position_only", help="the perception"
    )
    parser.add_argument(
        "--offset", type=finite_float(0.0, unit="m"), default=0.16, help="± feeder/site offset (m)"
    )
    parser.add_argument(
        "--blocks", type=integer(1, MAX_BLOCKS), default=1, help="blocks of the patch (1 to 4)"
    )
    parser.add_argument("--seed", type=seed_integer(), default=0, help="the first episode's seed")
    parser.add_argument(
        "--episodes", type=integer(1), default=1, help="episodes, seeds SEED, SEED+1..."
    )
    parser.add_argument("--no-video", action="store_true", help="write no video")
    parser.add_argument(
        "--width", type=integer(MIN_IMAGE_SIZE), default=480, help="image width (pixels)"
    )
    parser.add_argument(
        "--height", type=integer(MIN_IMAGE_SIZE), default=360, help="image height (pixels)"
    )
    parser.add_argument("--out", type=output_folder(), default="outputs", help="the output folder")
    args = parser.parse_args(argv)
    if args.strategy == "dmp_only" and args.blocks > 1:
        parser.error("dmp_only places one block (its demonstration is one whole assembly)")
    scene = build_scene(robot=args.robot, n_blocks=args.blocks)
    buffer = scene.model.vis.global_
    for name, size, most in (
        ("width", args.width, buffer.offwidth),
        ("height", args.height, buffer.offheight),
    ):
        if size > most:
            parser.error(
                f"argument --{name}: expected an integer from {MIN_IMAGE_SIZE} to {most} "
                f"(pixels: the scene's offscreen buffer), got {size}"
            )
    for camera in ("front", "top"):
        image = render(scene, camera, args.width, args.height)
        atomic_write(
            args.out / f"scene_{camera}.png",
            lambda handle, img=image: handle.write(iio.imwrite("<bytes>", img, extension=".png")),
        )
    atomic_write_text(args.out / "model_summary.json", json.dumps(summary(scene), indent=2) + "\n")
    records = []
    for index in range(args.episodes):
        seed = args.seed + index
        video = (
            None
            if args.no_video or index > 0
            else VideoRecorder(args.out / "assembly.mp4", args.width, args.height)
        )
        result = run_episode(
            args.strategy,
            robot=args.robot,
            perception=args.perception,
            pick_offset=args.offset,
            place_offset=args.offset,
            seed=seed,
            on_step=video,
            n_blocks=args.blocks,
            robot_model=args.robot_model,
        )
        if video is not None:
            frames = video.close()
            print(f"wrote {video.path} ({frames} frames)")
        if index == 0:
            robot = f"{args.robot} ({args.robot_model})"
            title = f"{args.strategy}, {robot}, {args.perception}, seed {seed}"
            figure = plot_trajectory(result.trajectory, args.out / "tcp_trajectory.png", title)
            print(f"wrote {figure}")
        records.append(episode_summary(result))
        print(
            f"seed {seed}: {'SUCCESS' if result.success else 'FAILURE'} — "
            f"{result.blocks_placed}/{result.n_blocks} placed, worst block "
            f"{result.position_error * 1e3:.1f} mm, {np.degrees(result.orientation_error):.1f}° "
            f"from its slot; {result.duration:.1f} s simulated in {result.compute_time:.1f} s; "
            f"peak contact (N) {forces_text(result.peak_forces)}; {result.run.reason}"
        )
    successes = sum(r["success"] for r in records)
    report = {"episodes": records, "successes": successes, "episodes_run": len(records)}
    write_output(args.out / "assembly_summary.json", json.dumps(report, indent=2) + "\n")
    print(f"{args.strategy}: {successes}/{len(records)} assembled; summary in {args.out}")
    return 0 if successes == len(records) else 1


if __name__ == "__main__":
    sys.exit(main())
