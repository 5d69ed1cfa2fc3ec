"""Interactive kinesthetic teaching in the MuJoCo viewer (needs a display).

The MuJoCo viewer shows the arm in gravity compensation; the person drags it with the viewer's
perturbation (double-click the gripper, then Ctrl + right mouse button). Keys: **F10**
(:data:`RECORD_KEY`) starts a recording, **F10** again stops it and writes the file; **F12**
(:data:`GRIPPER_KEY`) toggles the gripper (open / closed). Letters, digits, Enter, Space,
Backspace, Tab, the arrows, Page Up, ``[``, ``]``, ``-``, ``=`` and F1-F7 are taken by the viewer
(rendering flags, groups, panels, cameras) and F8/F9 by some of its versions.

Frames and units: world frame; metres, radians, seconds; quaternions (w, x, y, z).
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable
from pathlib import Path

from numpy.typing import ArrayLike

from hybrid_env.display import require_display
from hybrid_env.teaching.hand_path import GRIPPER_CLOSED, GRIPPER_OPEN
from hybrid_env.teaching.recording import (
    DEFAULT_JOINT_DAMPING,
    DEFAULT_SAMPLE_RATE,
    TeachableArm,
    gravity_compensation,
    record_sample,
    sample_stride,
    start_at,
)
from skills.demonstrations import Demonstration, RecordingBuffer

RECORD_KEY = 299
"""GLFW key code of F10: starts and stops a recording in the viewer."""

GRIPPER_KEY = 301
"""GLFW key code of F12: toggles the gripper in the viewer."""


def teach_interactive(
    sim: TeachableArm,
    start: ArrayLike,
    out: str | os.PathLike[str],
    *,
    sample_rate: float = DEFAULT_SAMPLE_RATE,
    joint_damping: float = DEFAULT_JOINT_DAMPING,
    report: Callable[[str], None] = print,
) -> Demonstration | None:
    """Teach by dragging the arm in the MuJoCo viewer (see the module documentation for keys).

    The arm starts at rest at ``start`` (rad) in gravity-compensation mode. **F10** starts a
    recording and **F10** again stops it and writes it to ``out`` (atomically; a later
    recording overwrites it); **F12** toggles the gripper. Closing the window ends the session;
    a recording still running is then stopped and written.

    Args:
        sim: the simulated work cell (a reset low-level env).
        start: the joint configuration (rad) to start from.
        out: the demonstration file (npz).
        sample_rate: recording rate (Hz).
        joint_damping: damping (N·m·s/rad) of the gravity-compensation mode.
        report: where messages go.

    Returns:
        The last demonstration written, or None if none was recorded.

    Raises:
        hybrid_env.display.NoDisplayError: no display to open the viewer on.
        TeachingSpecError: a bad sample rate or damping.
    """
    require_display("interactive teaching", "record headless with the simulated hand instead")
    import mujoco.viewer

    stride = sample_stride(sim, sample_rate)
    compensation = gravity_compensation(sim, joint_damping)
    start_at(sim, start)
    model, data, scene = sim.model, sim.data, sim.scene
    sim.loop.switch(compensation, data)
    keys: list[int] = []
    lock = threading.Lock()

    def on_key(keycode: int) -> None:
        if keycode in (RECORD_KEY, GRIPPER_KEY):
            with lock:
                keys.append(keycode)

    buffer: RecordingBuffer | None = None
    began = 0.0
    steps = 0
    written: Demonstration | None = None

    def finish() -> None:
        nonlocal buffer, written
        if buffer is None:
            return
        if len(buffer) < 10:
            report("recording too short (fewer than 10 samples); nothing written")
        else:
            written = buffer.to_demonstration(normalise=True)
            written.save(Path(out))
            report(
                f"wrote {out}: {written.duration:.2f} s, {written.path_length:.3f} m, "
                f"{len(written)} samples"
            )
        buffer = None

    report(
        "double-click the gripper and drag it with Ctrl + right mouse button; "
        "F10 starts/stops recording, F12 toggles the gripper; close the window to quit"
    )
    frame_steps = 16
    try:
        with mujoco.viewer.launch_passive(model, data, key_callback=on_key) as viewer:
            while viewer.is_running():
                tick = time.perf_counter()
                with lock:
                    pressed, keys[:] = list(keys), []
                for key in pressed:
                    if key == GRIPPER_KEY:
                        opening = float(data.ctrl[scene.gripper_actuator]) < 0.5
                        data.ctrl[scene.gripper_actuator] = (
                            GRIPPER_OPEN if opening else GRIPPER_CLOSED
                        )
                    elif buffer is None:
                        buffer = RecordingBuffer(record_joint_positions=True, record_gripper=True)
                        began, steps = float(data.time), 0
                        report("recording")
                    else:
                        finish()
                with viewer.lock():
                    for _ in range(frame_steps):
                        sim.physics_step()
                        steps += 1
                        if buffer is not None and steps % stride == 0:
                            record_sample(sim, buffer, float(data.time) - began)
                viewer.sync()
                remaining = frame_steps * model.opt.timestep - (time.perf_counter() - tick)
                if remaining > 0.0:
                    time.sleep(remaining)
    finally:
        finish()
        sim.loop.switch(sim.controller, data)
    return written
