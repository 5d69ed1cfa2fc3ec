"""Calibrate the overhead depth camera's extrinsics from a marker on the TCP, as on a real cell.

::

    python -m scripts.calibrate_camera [--robot iiwa14|iiwa7] [--mount-error DX,DY,DZ,RX,RY,RZ]
                                       [--poses N] [--layouts N] [--seed N]
                                       [--out FILE.json] [--report FILE.json]

The simulated cell's camera is mounted off its nominal pose by ``--mount-error`` (m, world,
then a rotation vector in degrees, camera frame; what a real cell's camera stand gets wrong).
The arm moves its TCP through the impedance controller (planned, followed, settled) to the
first ``--poses`` of :data:`~hybrid_env.perception.camera.calibration_poses.CALIBRATION_POSES`;
at each the marker on the palm is found in the colour image and placed in the world by the
forward kinematics of the measured joints; OpenCV's PnP solves the extrinsics
(:mod:`hybrid_env.perception.camera.calibration`). The calibration is written atomically to
``--out`` (kind ``camera_calibration``, version 1; the envs load it with
``camera_calibration=FILE``).

The report (``--report``, JSON; printed in short) gives the views (the marker's pixel, or why
it was not seen), the reprojection error, the camera's pose error before and after the
calibration (the simulation's truth: mm and degrees), and the block and slot estimator's
position error (mm, median and largest) on ``--layouts`` seeded layouts (feeder and assembly
site moved by up to ±10 cm) with the nominal pose and with the calibrated one.

Exit status: 0 when calibrated, 1 when the calibration failed (too few views show the marker,
a pose out of reach; the reason is printed), 2 for a rejected argument.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
from hybrid_env.perception.camera.calibration import (
    MIN_VIEWS,
    Calibration,
    CalibrationError,
    MarkerView,
    extrinsics_error,
    solve_extrinsics,
)
from hybrid_env.perception.camera.calibration_file import write_calibration
from hybrid_env.perception.camera.calibration_poses import CALIBRATION_POSES, CalibrationRun
from hybrid_env.perception.camera.estimator import Estimator
from hybrid_env.perception.camera.model import CameraModel
from hybrid_env.perception.camera.sensor import DepthCamera
from hybrid_env.perception.errors import ObjectNotSeenError
from hybrid_env.robot import ROBOT_NAMES
from skills.arguments import float_list, integer, seed_integer
from skills.cli import make_parser, run_main, write_output
from skills.file_arguments import output_file

LAYOUT_OFFSET = 0.1
"""Half-width (m) of the feeder's and the assembly site's offsets in the estimator check."""


def _parser() -> argparse.ArgumentParser:
    parser = make_parser("scripts.calibrate_camera", __doc__)
    parser.add_argument("--robot", choices=ROBOT_NAMES, default="iiwa14", help="the robot")
    parser.add_argument(
        "--mount-error",
        type=float_list(6, names="DX,DY,DZ,RX,RY,RZ", low=-10.0, high=10.0),
        default=(0.0,) * 6,
        help="the camera's mount error: m (world), then degrees (rotation vector, camera frame)",
    )
    parser.add_argument(
        "--poses",
        type=integer(MIN_VIEWS, len(CALIBRATION_POSES)),
        default=len(CALIBRATION_POSES),
        help="calibration poses visited",
    )
    parser.add_argument(
        "--layouts", type=integer(0, 1000), default=5, help="layouts of the estimator check"
    )
    parser.add_argument("--seed", type=seed_integer(), default=0, help="seed of the episode")
    parser.add_argument(
        "--out",
        type=output_file(".json", what="calibration file"),
        default=Path("outputs/camera_calibration.json"),
        help="the calibration file written",
    )
    parser.add_argument(
        "--report",
        type=output_file(".json", what="report"),
        default=Path("outputs/camera_calibration_report.json"),
        help="the report written",
    )
    return parser


def _pose_error(camera: CameraModel) -> dict[str, float]:
    distance, angle = extrinsics_error(camera)
    return {"position_mm": distance * 1e3, "angle_deg": math.degrees(angle)}


def estimator_errors(
    env: IiwaBlockAssemblyEnv,
    sensor: DepthCamera,
    cameras: dict[str, CameraModel],
    layouts: int,
    seed: int,
) -> dict[str, dict[str, object]]:
    """Block and slot position errors (mm) of the estimator with each of ``cameras`` (their
    nominal poses) on the same depth images of ``layouts`` seeded layouts, the arm at home."""
    estimators = {
        name: Estimator(camera, env.scene.config, env.scene.patch)
        for name, camera in cameras.items()
    }
    errors: dict[str, dict[str, list[float]]] = {n: {"block": [], "slot": []} for n in cameras}
    failures: dict[str, list[str]] = {name: [] for name in cameras}
    rng = np.random.default_rng(seed)
    for layout in range(layouts):
        env.reset(seed=seed + 1 + layout)
        depth = sensor.capture(env.data, rng).depth
        truth = {
            "block": env.data.xpos[env.scene.block_bodies[0]],
            "slot": env.scene.target_pose(0)[0],
        }
        for name, estimator in estimators.items():
            try:
                view = estimator.view(depth)
                found = {"block": view.block(0), "slot": view.slot(0)}
            except ObjectNotSeenError as error:
                failures[name].append(f"layout {layout}: {error}")
                continue
            for target, estimate in found.items():
                error = float(np.linalg.norm(estimate.position - truth[target]))
                errors[name][target].append(error * 1e3)
    return {
        name: {
            **{
                f"{target}_mm": {"median": float(np.median(v)), "max": float(np.max(v))}
                for target, v in errors[name].items()
                if v
            },
            "failures": failures[name],
        }
        for name in cameras
    }


def _views(views: list[MarkerView], calibration: Calibration) -> list[dict[str, object]]:
    return [
        {
            "world_m": [round(float(v), 5) for v in view.world],
            "pixel": None if view.reason else [round(float(v), 3) for v in view.pixel],
            "reason": view.reason,
            "inlier": i in calibration.inliers,
        }
        for i, view in enumerate(views)
    ]


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Calibrate and check (see the module documentation); returns the report."""
    error = np.array(args.mount_error, dtype=float)
    error[3:] = np.radians(error[3:])
    env = IiwaBlockAssemblyEnv(
        robot=args.robot, pick_offset=LAYOUT_OFFSET, place_offset=LAYOUT_OFFSET
    )
    try:
        env.reset(seed=args.seed)
        actual = CameraModel(mount_error=tuple(error))
        sensor = DepthCamera(env.model, actual)
        calibration_run = CalibrationRun(env, sensor)
        try:
            views = calibration_run.views(
                CALIBRATION_POSES[: args.poses], np.random.default_rng(args.seed)
            )
        finally:
            calibration_run.close()
        calibration = solve_extrinsics(actual, views)
        write_calibration(args.out, calibration, actual)
        calibrated = calibration.mounted_as(actual)
        check = estimator_errors(
            env, sensor, {"nominal": actual, "calibrated": calibrated}, args.layouts, args.seed
        )
        sensor.close()
    finally:
        env.close()
    return {
        "calibration_file": str(args.out),
        "robot": args.robot,
        "mount_error": [float(v) for v in args.mount_error],
        "views_seen": calibration.n_views,
        "views": _views(views, calibration),
        "rms_px": calibration.rms,
        "pose_error_before": _pose_error(actual),
        "pose_error_after": _pose_error(calibrated),
        "estimator": check,
    }


def _summary(report: dict[str, Any]) -> str:
    before, after = report["pose_error_before"], report["pose_error_after"]
    lines = [
        f"views: {report['views_seen']} of {len(report['views'])} show the marker; "
        f"reprojection RMS {report['rms_px']:.2f} px",
        f"camera pose error: before {before['position_mm']:.1f} mm, {before['angle_deg']:.2f}°; "
        f"after {after['position_mm']:.2f} mm, {after['angle_deg']:.3f}°",
    ]
    for name, errors in report["estimator"].items():
        parts = [
            f"{target} {errors[f'{target}_mm']['median']:.1f} / {errors[f'{target}_mm']['max']:.1f}"
            for target in ("block", "slot")
            if f"{target}_mm" in errors
        ]
        failed = f", {len(errors['failures'])} not seen" if errors["failures"] else ""
        lines.append(f"estimator, {name} pose: {', '.join(parts)} mm (median / max){failed}")
    lines.append(f"calibration: {report['calibration_file']}")
    return "\n".join(lines)


def _main(argv: list[str] | None) -> None:
    parser = _parser()
    args = parser.parse_args(argv)
    if Path(args.out).resolve() == Path(args.report).resolve():
        parser.error(f"--out and --report name the same file {args.out}: give two files")
    report = run(args)
    write_output(args.report, json.dumps(report, indent=2) + "\n")
    print(_summary(report))
    print(f"report: {args.report}")


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (see the module docstring)."""
    return run_main(_main, argv, failures=(CalibrationError,))


if __name__ == "__main__":
    sys.exit(main())
