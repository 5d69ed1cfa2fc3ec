"""Camera perception: estimation error and time of the block and slot from the overhead camera.

The overhead D435 model (:mod:`hybrid_env.perception.camera`) looks at the work cell at seeded
layouts (feeder and assembly site each moved uniformly within ±16 cm, the uniform16 condition)
of several Voronoi patches; the estimator, which sees only the noisy depth image and the
nominal calibration, reports the block's and the slot's positions and yaws. Conditions, each
on its own seeded layouts:

- ``clear``: the arm at its home configuration (out of the way), camera 1.0 m above the table;
- ``hand``: the same layouts with the hand in view, its TCP 10-15 cm above a point 4-12 cm
  beside the block (IK, gripper pointing down);
- ``height_<h>``: the camera ``h`` m above the table (fewer layouts, patch seed 0);
- ``mis_mounted``: the camera mounted 1 cm low, 5 mm off in x, tilted by 0.5° and 0.3° and
  turned by 0.2° about its axis, the estimator knowing only the nominal pose (the table-plane
  fit corrects height and tilt; x, y and the turn remain).

Per condition: the share of estimates made (an ObjectNotSeenError otherwise, with its reasons
counted), and the position (mm) and yaw (°) errors' median, 95th percentile and maximum. Time:
per estimate (table plane + block + slot, with yaws), wall-clock and process CPU time, and the
rendering of one capture, separately. A figure of the error histograms and one image with its
estimate drawn on it.

Usage: ``python -m benchmarks.perception [--quick] --json OUT.json [--figure PNG]``
"""

from __future__ import annotations

import io
import json
import math
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from hybrid_env.execution import (
    Outcome,
    StopSignals,
    add_backend_arguments,
    backend_spec,
    interrupted,
    make_backend,
    run_tasks,
)
from hybrid_env.perception import ObjectNotSeenError
from hybrid_env.perception.camera.estimator import Estimator, View
from hybrid_env.perception.camera.model import CameraModel
from hybrid_env.perception.camera.sensor import DepthCamera
from hybrid_env.scene import HOME_Q, Scene, build_scene
from skills import spatial
from skills.arguments import integer
from skills.cli import make_parser, run_main, write_output
from skills.file_arguments import output_file
from skills.fileio import atomic_write
from skills.planning import IKSolver

OFFSET = 0.16
"""Half-width (m) of the uniform feeder and assembly-site offsets."""
PATCH_SEEDS = (0, 1, 2, 3)
"""Voronoi patches of the ``clear`` and ``hand`` conditions."""
HEIGHTS = (0.8, 1.0, 1.2)
"""Camera heights (m above the table) compared."""
MOUNT_ERROR = (0.005, 0.0, -0.01, math.radians(0.5), math.radians(-0.3), math.radians(0.2))
"""The ``mis_mounted`` camera's mount error: translation (m, world), rotation vector (rad)."""
HAND_HEIGHT = (0.10, 0.15)
HAND_BESIDE = (0.04, 0.12)
"""Range (m) of the TCP's height above the block top and of its distance beside the block."""
DOCS_FIGURE = Path("docs/perception.png")
"""Default figure path."""


def _yaw(quat: np.ndarray) -> float:
    return 2.0 * math.atan2(quat[3], quat[0])


def _angle(a: float, b: float) -> float:
    return abs(math.atan2(math.sin(a - b), math.cos(a - b)))


def _hand_near(scene: Scene, data: mujoco.MjData, ik: IKSolver, rng: np.random.Generator) -> None:
    """Put the arm at rest with its TCP beside and above block 0 (see the module docstring)."""
    down = spatial.from_matrix(data.site_xmat[scene.tcp_site])
    block = data.xpos[scene.block_bodies[0]]
    for _ in range(10):
        angle = rng.uniform(-math.pi, math.pi)
        beside = rng.uniform(*HAND_BESIDE) * np.array([math.cos(angle), math.sin(angle), 0.0])
        goal = block + beside + [0.0, 0.0, 0.02 + rng.uniform(*HAND_HEIGHT)]
        result = ik.solve_pose(goal, down, HOME_Q)
        if result.success:
            scene.reset(data, result.q)
            return


def _errors(scene: Scene, data: mujoco.MjData, view: View) -> dict[str, Any]:
    """The block's and the slot's position (m) and yaw (rad) errors, or why not seen."""
    body = scene.block_bodies[0]
    slot_position, slot_quat = scene.target_pose(0)
    found: dict[str, Any] = {}
    truths = {
        "block": (data.xpos[body], _yaw(data.xquat[body]), lambda: view.block(0, yaw=True)),
        "slot": (slot_position, _yaw(slot_quat), lambda: view.slot(0, yaw=True)),
    }
    for target, (position, yaw, estimate) in truths.items():
        try:
            seen = estimate()
        except ObjectNotSeenError as error:
            found[target] = str(error).split(":")[1].strip()
            continue
        found[target] = (float(np.linalg.norm(seen.position - position)), _angle(seen.yaw, yaw))
    return found


def run_condition(
    patch_seeds: tuple[int, ...],
    layouts: int,
    *,
    height: float = 1.0,
    mount_error: tuple[float, ...] = (0.0,) * 6,
    hand: bool = False,
    seed: int = 0,
) -> list[dict[str, Any]]:
    """One record per layout: errors (or reasons), render and estimate times (s)."""
    records = []
    for patch_seed in patch_seeds:
        scene = build_scene(block_seed=patch_seed)
        data = mujoco.MjData(scene.model)
        nominal = CameraModel.overhead(height)
        sensor = DepthCamera(scene.model, CameraModel.overhead(height, mount_error=mount_error))
        estimator = Estimator(nominal, scene.config, scene.patch)
        ik = IKSolver(scene.robot.model, scene.robot.tcp_frame, rest=HOME_Q)
        rng = np.random.default_rng([seed, patch_seed])
        home_feeder, home_site = scene.feeder_xy.copy(), scene.assembly_xy.copy()
        for _ in range(layouts):
            scene.move_layout(
                home_feeder + rng.uniform(-OFFSET, OFFSET, 2),
                home_site + rng.uniform(-OFFSET, OFFSET, 2),
            )
            scene.reset(data)
            if hand:
                _hand_near(scene, data, ik, rng)
            start = time.perf_counter()
            depth = sensor.capture(data, rng).depth
            render = time.perf_counter() - start
            start, cpu = time.perf_counter(), time.process_time()
            try:
                view = estimator.view(depth)
                found = _errors(scene, data, view)
            except ObjectNotSeenError as error:
                found = {"block": str(error), "slot": str(error)}
            wall, cpu = time.perf_counter() - start, time.process_time() - cpu
            records.append({**found, "render_s": render, "estimate_s": wall, "estimate_cpu_s": cpu})
        sensor.close()
    return records


def summarise(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Per target: seen share, reasons, position (mm) and yaw (°) median, p95, max."""
    summary: dict[str, Any] = {"layouts": len(records)}
    for target in ("block", "slot"):
        seen = [r[target] for r in records if isinstance(r[target], tuple)]
        reasons = Counter(r[target] for r in records if isinstance(r[target], str))
        row: dict[str, Any] = {"seen": len(seen) / len(records), "not_seen": dict(reasons)}
        for index, (name, scale) in enumerate((("position_mm", 1e3), ("yaw_deg", 180 / math.pi))):
            values = np.array([s[index] for s in seen]) * scale
            row[name] = (
                {q: float(np.percentile(values, p)) for q, p in (("median", 50), ("p95", 95))}
                | {"max": float(values.max())}
                if len(values)
                else {}
            )
        summary[target] = row
    for key in ("render_s", "estimate_s", "estimate_cpu_s"):
        values = np.array([r[key] for r in records]) * 1e3
        summary[key.replace("_s", "_ms")] = {
            "median": float(np.median(values)),
            "p95": float(np.percentile(values, 95)),
        }
    return summary


def overlay(path: Path) -> None:
    """One RGB image of a seeded layout with the estimated block and slot outlines drawn."""
    import cv2

    scene = build_scene()
    data = mujoco.MjData(scene.model)
    rng = np.random.default_rng(7)
    scene.move_layout(
        scene.feeder_xy + rng.uniform(-OFFSET, OFFSET, 2),
        scene.assembly_xy + rng.uniform(-OFFSET, OFFSET, 2),
    )
    scene.reset(data)
    camera = CameraModel()
    sensor = DepthCamera(scene.model, camera)
    image = sensor.capture(data, rng, rgb=True)
    view = Estimator(camera, scene.config, scene.patch).view(image.depth)
    spec = scene.patch.blocks[scene.patch.targets[0]]
    picture = np.ascontiguousarray(image.rgb)
    for estimate, top in ((view.block(0, yaw=True), spec.height / 2), (view.slot(0, yaw=True), 0)):
        c, s = math.cos(estimate.yaw), math.sin(estimate.yaw)
        corners = spec.polygon @ np.array([[c, s], [-s, c]]) + estimate.position[:2]
        z = np.full((len(corners), 1), estimate.position[2] + top)
        pixels = camera.project(np.hstack([corners, z])).round().astype(np.int32)
        cv2.polylines(picture, [pixels], True, (40, 255, 40), 2)
        centre = camera.project(estimate.position).round().astype(int)
        cv2.drawMarker(
            picture, tuple(int(v) for v in centre), (40, 255, 40), cv2.MARKER_CROSS, 12, 2
        )
    sensor.close()
    encoded = cv2.imencode(".png", cv2.cvtColor(picture, cv2.COLOR_RGB2BGR))[1]
    atomic_write(path, lambda handle: handle.write(encoded.tobytes()))


def figure(path: Path, records: dict[str, list[dict[str, Any]]]) -> None:
    """Histograms of the block and slot position and yaw errors, clear view and hand in view."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(14, 3.2))
    panels = [
        ("block", 0, 1e3, "mm"),
        ("block", 1, 180 / math.pi, "°"),
        ("slot", 0, 1e3, "mm"),
        ("slot", 1, 180 / math.pi, "°"),
    ]
    for axis, (target, index, scale, unit) in zip(axes, panels, strict=True):
        for condition in ("clear", "hand"):
            values = [
                r[target][index] * scale for r in records[condition] if isinstance(r[target], tuple)
            ]
            axis.hist(values, bins=30, alpha=0.6, label=f"{condition} ({len(values)})")
        axis.set_xlabel(f"{target} {'position' if index == 0 else 'yaw'} error ({unit})")
        axis.legend(fontsize=8)
    axes[0].set_ylabel("layouts")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    atomic_write(path, lambda handle: handle.write(buffer.getvalue()))


def table(summaries: dict[str, dict[str, Any]]) -> str:
    """The summaries as a text table: seen %, median / p95 / max of each error."""
    lines = [
        f"{'condition':12s} {'n':>4s} {'target':6s} {'seen':>5s} {'pos mm med/p95/max':>20s} "
        f"{'yaw ° med/p95/max':>18s} {'est ms':>7s} {'cpu ms':>7s} {'render ms':>9s}"
    ]
    for name, summary in summaries.items():
        for target in ("block", "slot"):
            row = summary[target]
            cells = [
                "/".join(f"{row[key][q]:.1f}" for q in ("median", "p95", "max"))
                if row[key]
                else "-"
                for key in ("position_mm", "yaw_deg")
            ]
            lines.append(
                f"{name:12s} {summary['layouts']:4d} {target:6s} {row['seen']:5.0%} "
                f"{cells[0]:>20s} {cells[1]:>18s} {summary['estimate_ms']['median']:7.1f} "
                f"{summary['estimate_cpu_ms']['median']:7.1f} {summary['render_ms']['median']:9.0f}"
            )
    return "\n".join(lines)


def conditions(quick: bool) -> list[dict[str, Any]]:
    """The benchmark's tasks: one per condition and patch seed, each the keyword arguments of
    :func:`run_condition` plus the condition's ``name``."""
    layouts, few = (3, 2) if quick else (50, 25)
    todo = [
        {"name": name, "patch_seeds": (patch_seed,), "layouts": layouts, "hand": hand}
        for name, hand in (("clear", False), ("hand", True))
        for patch_seed in PATCH_SEEDS
    ]
    todo += [
        {"name": f"height_{h}", "patch_seeds": (0,), "layouts": few, "height": h, "seed": 1}
        for h in HEIGHTS
    ]
    todo.append(
        {
            "name": "mis_mounted",
            "patch_seeds": (0,),
            "layouts": few,
            "mount_error": MOUNT_ERROR,
            "seed": 2,
        }
    )
    return todo


def run_task(task: dict[str, Any]) -> list[dict[str, Any]]:
    """Run one task of :func:`conditions` (a worker's function)."""
    kwargs = {key: value for key, value in task.items() if key != "name"}
    return run_condition(**kwargs)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Run the benchmark, print a table and write the JSON file and the figures."""
    parser = make_parser("benchmarks.perception", __doc__)
    parser.add_argument("--quick", action="store_true", help="a few layouts per condition")
    parser.add_argument("--json", type=output_file(".json"), required=True, help="output JSON file")
    parser.add_argument(
        "--figure", type=output_file(".png"), default=DOCS_FIGURE, help="histogram figure (PNG)"
    )
    parser.add_argument(
        "--workers",
        type=integer(1),
        default=1,
        help="tasks at a time (default 1: the estimate times are measured alone)",
    )
    add_backend_arguments(parser)
    args = parser.parse_args(argv)
    backend = backend_spec(args)
    todo = conditions(args.quick)
    command = [
        sys.executable,
        "-m",
        "benchmarks.perception",
        *(sys.argv[1:] if argv is None else argv),
    ]
    done: dict[int, list[dict[str, Any]]] = {}

    def keep(outcome: Outcome) -> None:
        if outcome.error is not None:
            raise outcome.error
        done[todo.index(outcome.argument)] = outcome.value

    with StopSignals() as stop, make_backend(backend, args.workers) as pool:
        report = run_tasks(pool, run_task, todo, keep, stop)
    if report.signum is not None:
        raise interrupted(stop, f"{len(done)} of {len(todo)} tasks finished (not written)", command)
    records: dict[str, list[dict[str, Any]]] = {}
    for index in sorted(done):
        records.setdefault(todo[index]["name"], []).extend(done[index])
    summaries = {name: summarise(found) for name, found in records.items()}
    print(table(summaries))
    figure(Path(args.figure), records)
    overlay(Path(args.figure).with_name(Path(args.figure).stem + "_overlay.png"))
    report_document = {
        "benchmark": "perception",
        "camera": "Intel RealSense D435 depth model, 848 x 480, 87° HFOV, overhead",
        "offset_m": OFFSET,
        "patch_seeds": list(PATCH_SEEDS),
        "workers": args.workers,
        "backend": backend.describe(),
        "conditions": summaries,
    }
    write_output(args.json, json.dumps(report_document, indent=2) + "\n")
    return report_document


if __name__ == "__main__":
    sys.exit(run_main(main))
