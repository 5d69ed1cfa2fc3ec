"""Tests of hybrid_env.viewer: the framing view (checked in MuJoCo's own renderer), the overlay,
the key collection, the viewer's life cycle on a window-less handle and, under a virtual X
display where one is installed, that closing the real viewer lets the process exit cleanly.

Frames and units: world frame; metres; camera angles in degrees.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import fake_viewer
import mujoco
import numpy as np
import pytest

from hybrid_env import viewer as desk
from hybrid_env.robot import ROBOT_NAMES
from hybrid_env.scene import HOME_Q, Scene, build_scene
from hybrid_env.viewer import (
    DRAG_KEYS,
    STATE_WIDTH,
    VIEWER_KEYS,
    DeskViewer,
    FramePacer,
    KeyBinding,
    KeyPresses,
    overlay_texts,
    work_cell_view,
)

ROOT = Path(__file__).resolve().parents[2]
WINDOW = (533, 853)
"""Height and width (pixels) of the viewer's window on a 1280 x 800 screen."""


@pytest.fixture(scope="module", params=ROBOT_NAMES)
def cell(request: pytest.FixtureRequest) -> Iterator[tuple[Scene, mujoco.MjData]]:
    scene = build_scene(robot=request.param, n_blocks=3, block_seed=0)
    data = mujoco.MjData(scene.model)
    scene.reset(data, HOME_Q)
    mujoco.mj_forward(scene.model, data)
    yield scene, data


def visible_geoms(scene: Scene, data: mujoco.MjData, camera: mujoco.MjvCamera) -> np.ndarray:
    """The geom id seen at each pixel of a window-sized image from ``camera`` (-1: none)."""
    height, width = WINDOW
    with mujoco.Renderer(scene.model, height=height, width=width) as renderer:
        renderer.enable_segmentation_rendering()
        renderer.update_scene(data, camera)
        ids, types = np.moveaxis(renderer.render(), -1, 0)
    return np.where(types == int(mujoco.mjtObj.mjOBJ_GEOM), ids, -1)


@pytest.mark.slow
def test_the_view_frames_the_whole_arm_and_the_work_cell(
    cell: tuple[Scene, mujoco.MjData],
) -> None:
    scene, data = cell
    model = scene.model
    camera = mujoco.MjvCamera()
    work_cell_view(model, data, aspect=WINDOW[1] / WINDOW[0]).apply(camera)
    seen = visible_geoms(scene, data, camera)
    arm = np.isin(seen, scene.robot_geoms)
    assert arm.sum() > 0.04 * arm.size, "the arm fills too little of the window"
    border = np.concatenate([arm[0], arm[-1], arm[:, 0], arm[:, -1]])
    assert not border.any(), "the arm is cut off by the window's edge"
    for name in ("feeder", "assembly_plate", "block_0", "block_1", "block_2"):
        assert (seen == model.geom(name).id).any(), f"{name} is out of view"


@pytest.mark.slow
def test_the_viewers_default_view_misses_the_arm(cell: tuple[Scene, mujoco.MjData]) -> None:
    scene, data = cell
    camera = mujoco.MjvCamera()
    mujoco.mjv_defaultCamera(camera)
    seen = visible_geoms(scene, data, camera)
    assert np.isin(seen, scene.robot_geoms).sum() < 0.01 * seen.size


def test_the_overlay_lists_the_keys_and_the_state() -> None:
    store = KeyBinding((257, 335), "Enter", "store the joints as 'taught'")
    long_line = "not stored: " + "collides with the table; " * 8
    keys, state = overlay_texts("store_configuration taught", [store], ["on", long_line], drag=True)
    labels, actions = keys[2].split("\n"), keys[3].split("\n")
    assert labels[:2] == ["store_configuration taught", "Enter"]
    assert actions[1] == "store the joints as 'taught'"
    rows = list(zip(labels[2:], actions[2:], strict=True))
    assert rows == [*DRAG_KEYS, *VIEWER_KEYS]
    assert rows[-1] == ("close the window or Ctrl + Q", "quit")
    assert keys[:2] == (desk.OVERLAY_FONT, desk.KEYS_CORNER)
    assert state[:2] == (desk.OVERLAY_FONT, desk.STATE_CORNER)
    lines = state[2].split("\n")
    assert lines[0] == "on" and len(lines) > 2
    assert max(map(len, lines)) <= STATE_WIDTH
    assert " ".join(lines[1:]) == long_line.strip()
    (only_keys,) = overlay_texts("move_to home -> grasp", [], [])
    assert "Double-click a link" not in only_keys[2] and "quit" in only_keys[3]


def test_key_presses_collect_the_bound_keys_in_order() -> None:
    keys = KeyPresses([299, 301])
    for code in (65, 299, 257, 301, 299):
        keys(code)
    assert keys.take() == [299, 301, 299]
    assert keys.take() == []


def test_the_viewer_opens_framed_shows_state_and_closes(
    monkeypatch: pytest.MonkeyPatch, cell: tuple[Scene, mujoco.MjData]
) -> None:
    scene, data = cell
    handles = fake_viewer.install(monkeypatch, keys={2: 299, 3: 65}, frames=5)
    bindings = [KeyBinding((299,), "F10", "record")]
    with DeskViewer(scene.model, data, title="teach", bindings=bindings) as viewer:
        (handle,) = handles
        assert handle.options == {"show_left_ui": False, "show_right_ui": False}
        expected = work_cell_view(scene.model, data)
        assert np.allclose(handle.cam.lookat, expected.lookat)
        assert handle.cam.distance == pytest.approx(expected.distance)
        assert handle.cam.azimuth == pytest.approx(desk.VIEW_AZIMUTH)
        assert handle.cam.elevation == pytest.approx(desk.VIEW_ELEVATION)
        assert "F10" in handle.overlay() and "Ctrl + Q" in handle.overlay()
        frames = 0
        while viewer.is_running():
            viewer.sync()
            frames += 1
        assert frames == 5 and viewer.pressed() == [299]
        viewer.show("recording: ON")
        assert handle.overlay().endswith("recording: ON")
        viewer.show("recording: ON")
        assert len(handle.shown) == 2, "unchanged lines are not sent again"
    assert handle.closed and not viewer.is_running()
    viewer.sync()
    viewer.show("after")
    assert len(handle.shown) == 2


def test_the_pacer_sleeps_the_rest_of_each_period(monkeypatch: pytest.MonkeyPatch) -> None:
    clock = [100.0]
    slept: list[float] = []

    def sleep(seconds: float) -> None:
        slept.append(round(seconds, 9))
        clock[0] += seconds

    monkeypatch.setattr(desk.time, "perf_counter", lambda: clock[0])
    monkeypatch.setattr(desk.time, "sleep", sleep)
    pacer = FramePacer(0.016)
    pacer.wait()
    clock[0] += 0.010
    pacer.wait()
    clock[0] += 0.5
    pacer.wait()
    assert slept == [0.016, 0.006, 0.016]


QUIT_SCRIPT = textwrap.dedent(
    """
    import mujoco
    from hybrid_env.scene import HOME_Q, build_scene
    from hybrid_env.viewer import DeskViewer

    scene = build_scene(robot="iiwa14", n_blocks=1, block_seed=0)
    data = mujoco.MjData(scene.model)
    scene.reset(data, HOME_Q)
    with DeskViewer(scene.model, data, title="quit test") as viewer:
        for _ in range(3):
            mujoco.mj_step(scene.model, data)
            viewer.sync()
    print("closed", viewer.is_running())
    """
)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="needs xvfb-run (apt: xvfb)")
def test_closing_the_real_viewer_lets_the_process_exit() -> None:
    command = ["xvfb-run", "-a", "-s", "-screen 0 1280x800x24", sys.executable, "-c", QUIT_SCRIPT]
    env = {"PATH": "/usr/bin:/bin", "MUJOCO_GL": "glfw", "PYTHONPATH": str(ROOT)}
    done = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip().endswith("closed False")
