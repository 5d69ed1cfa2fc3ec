"""The project's main job, headless.

For now (the assembly strategies are still being built) it builds the work cell, renders it
from the front and the top camera to PNG files and prints a model summary: the robot's limits,
masses, the blocks and their target poses. It grows into the hybrid assembly demo.

Usage: ``python -m scripts.run_assembly [--robot iiwa14] [--out outputs]``
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import imageio.v3 as iio
import mujoco
import numpy as np

from hybrid_env.robot import ROBOT_NAMES
from hybrid_env.scene import Scene, build_scene
from skills.fileio import atomic_write, atomic_write_text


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


def main(argv: list[str] | None = None) -> None:
    """Render the work cell and write the summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", choices=ROBOT_NAMES, default="iiwa14")
    parser.add_argument("--n-blocks", type=int, default=3)
    parser.add_argument("--block-seed", type=int, default=0)
    parser.add_argument("--width", type=int, default=960)
    parser.add_argument("--height", type=int, default=720)
    parser.add_argument("--out", type=Path, default=Path("outputs"))
    args = parser.parse_args(argv)
    scene = build_scene(robot=args.robot, n_blocks=args.n_blocks, block_seed=args.block_seed)
    for camera in ("front", "top"):
        image = render(scene, camera, args.width, args.height)
        path = args.out / f"scene_{camera}.png"
        atomic_write(
            path,
            lambda handle, img=image: handle.write(iio.imwrite("<bytes>", img, extension=".png")),
        )
        print(f"wrote {path}")
    facts = summary(scene)
    atomic_write_text(args.out / "model_summary.json", json.dumps(facts, indent=2) + "\n")
    print(f"wrote {args.out / 'model_summary.json'}")
    print(
        f"{facts['robot']}: nq={facts['nq']} nv={facts['nv']} nu={facts['nu']} "
        f"bodies={facts['nbody']} geoms={facts['ngeom']} robot mass={facts['robot_mass_kg']} kg, "
        f"dt={facts['timestep_s']} s"
    )
    for block in facts["blocks"]:
        print(
            f"  {block['name']}: cell {block['cell']}, {block['mass_kg']} kg, "
            f"{block['across_m']} m across, target {block['target_position_m']}"
        )


if __name__ == "__main__":
    main()
