"""Interactive kinesthetic teaching in the MuJoCo viewer (needs a display).

The viewer (:class:`hybrid_env.viewer.DeskViewer`: framed on the work cell, the keys and the
state on screen) shows the arm in gravity compensation; the person drags it with the viewer's
perturbation (double-click the gripper, then Ctrl + right mouse button). Keys: **F10**
(:data:`RECORD_KEY`) starts a recording, **F10** again stops it and writes the file; **F12**
(:data:`GRIPPER_KEY`) toggles the gripper (open / closed); closing the window (or Ctrl + Q)
ends the session. The overlay shows that gravity compensation is on, whether a recording runs
(its duration so far, whole seconds: the overlay changes at most once a second), the gripper and
the last file written. Letters, digits,
Enter, Space, Backspace, Tab, the arrows, Page Up, ``[``, ``]``, ``-``, ``=`` and F1-F7 are taken
by the viewer (rendering flags, groups, panels, cameras) and F8/F9 by some of its versions.

:class:`TeachingSession` holds what the keys do and what the overlay shows, so that it runs
without a window too.

Frames and units: world frame; metres, radians, seconds; quaternions (w, x, y, z).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

from numpy.typing import ArrayLike

from hybrid_env.display import require_display
from hybrid_env.robot import GRIPPER_CLOSED, GRIPPER_OPEN
from hybrid_env.teaching.recording import (
    DEFAULT_JOINT_DAMPING,
    DEFAULT_SAMPLE_RATE,
    TeachableArm,
    gravity_compensation,
    record_sample,
    sample_stride,
    start_at,
)
from hybrid_env.viewer import DeskViewer, FramePacer, KeyBinding
from skills.demonstrations import Demonstration, RecordingBuffer

RECORD_KEY = 299
"""GLFW key code of F10: starts and stops a recording in the viewer."""

GRIPPER_KEY = 301
"""GLFW key code of F12: toggles the gripper in the viewer."""

FRAME_STEPS = 16
"""Physics steps per viewer frame (16 ms of simulated time, shown in real time)."""

MIN_SAMPLES = 10
"""Fewest samples of a recording that is written."""

BINDINGS = (
    KeyBinding((RECORD_KEY,), "F10", "start / stop recording (stop writes the file)"),
    KeyBinding((GRIPPER_KEY,), "F12", "open / close the gripper"),
)
"""The keys of the teaching viewer."""


class TeachingSession:
    """What the keys of the teaching viewer do, and the state its overlay shows.

    Args:
        sim: the simulated work cell, in gravity-compensation mode.
        out: the demonstration file (npz).
        stride: physics steps per recorded sample.
        report: where messages go.
    """

    def __init__(
        self,
        sim: TeachableArm,
        out: str | os.PathLike[str],
        stride: int,
        report: Callable[[str], None] = print,
    ) -> None:
        self.sim = sim
        self.out = Path(out)
        self.stride = stride
        self.report = report
        self.buffer: RecordingBuffer | None = None
        self.written: Demonstration | None = None
        self.message = f"F10 records into {self.out}"
        self._began = 0.0
        self._steps = 0

    @property
    def gripper_open(self) -> bool:
        """Whether the gripper is commanded open."""
        return float(self.sim.data.ctrl[self.sim.scene.gripper_actuator]) >= 0.5

    def press(self, key: int) -> None:
        """Carry out a key of :data:`BINDINGS` (a GLFW code); other keys are ignored."""
        if key == GRIPPER_KEY:
            opening = not self.gripper_open
            self.sim.data.ctrl[self.sim.scene.gripper_actuator] = (
                GRIPPER_OPEN if opening else GRIPPER_CLOSED
            )
        elif key == RECORD_KEY and self.buffer is None:
            self.buffer = RecordingBuffer(record_joint_positions=True, record_gripper=True)
            self._began, self._steps = float(self.sim.data.time), 0
            self.message = f"recording into {self.out}"
            self.report(self.message)
        elif key == RECORD_KEY:
            self.finish()

    def step(self) -> None:
        """Advance the physics one step, recording a sample every :attr:`stride` steps."""
        self.sim.physics_step()
        self._steps += 1
        if self.buffer is not None and self._steps % self.stride == 0:
            record_sample(self.sim, self.buffer, float(self.sim.data.time) - self._began)

    def finish(self) -> None:
        """Stop a running recording and write it (if it has :data:`MIN_SAMPLES`)."""
        buffer, self.buffer = self.buffer, None
        if buffer is None:
            return
        if len(buffer) < MIN_SAMPLES:
            self.message = (
                f"recording too short (fewer than {MIN_SAMPLES} samples); nothing written"
            )
        else:
            self.written = buffer.to_demonstration(normalise=True)
            self.written.save(self.out)
            self.message = (
                f"wrote {self.out}: {self.written.duration:.2f} s, "
                f"{self.written.path_length:.3f} m, {len(self.written)} samples"
            )
        self.report(self.message)

    def state(self) -> list[str]:
        """The overlay's state lines: gravity compensation, recording, gripper, last message."""
        if self.buffer is None:
            recording = "recording: off"
        else:
            elapsed = int(float(self.sim.data.time) - self._began)
            recording = f"recording: ON ({elapsed} s)"
        gripper = "open" if self.gripper_open else "closed"
        return ["gravity compensation: on", recording, f"gripper: {gripper}", self.message]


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
    stride = sample_stride(sim, sample_rate)
    compensation = gravity_compensation(sim, joint_damping)
    start_at(sim, start)
    sim.loop.switch(compensation, sim.data)
    session = TeachingSession(sim, out, stride, report)
    report(
        "double-click the gripper and drag it with Ctrl + right mouse button; "
        "F10 starts/stops recording, F12 toggles the gripper; close the window to quit"
    )
    pacer = FramePacer(FRAME_STEPS * sim.model.opt.timestep)
    viewer = DeskViewer(
        sim.model, sim.data, title="record_demonstration", bindings=BINDINGS, drag=True
    )
    try:
        with viewer:
            while viewer.is_running():
                for key in viewer.pressed():
                    session.press(key)
                with viewer.lock():
                    for _ in range(FRAME_STEPS):
                        session.step()
                viewer.show(*session.state())
                viewer.sync()
                pacer.wait()
    finally:
        session.finish()
        sim.loop.switch(sim.controller, sim.data)
    return session.written
