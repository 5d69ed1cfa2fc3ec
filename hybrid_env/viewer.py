"""The MuJoCo viewer at the desk: framed on the work cell, with the keys and the state on screen.

Every interactive window of the project (``scripts.store_configuration``,
``scripts.record_demonstration --interactive``, ``scripts.move_to --viewer``, the envs'
``render_mode="human"``) opens through :class:`DeskViewer`, a thin layer over
:func:`mujoco.viewer.launch_passive` that

- points the free camera at the arm and the work cell (:func:`work_cell_view`: seen from the
  front right like the scene's ``front`` camera, from the distance at which the arm's links,
  the blocks, the feeder and the assembly site fit into the window) instead of the viewer's
  default view of the world origin, under the table;
- shows an overlay: the program's keys with the viewer's own (:data:`VIEWER_KEYS`) in the top
  left corner, and the program's state lines (stored, recording, gravity compensation, the
  reach's outcome) in the bottom left corner (:func:`overlay_texts`);
- hides the viewer's side panels (Tab and Shift + Tab show them);
- collects the program's keys pressed in the window for its main loop (:class:`KeyPresses`:
  the viewer calls it on its own thread);
- closes the window explicitly and waits for the viewer's threads to end
  (:meth:`DeskViewer.close`), so the process exits cleanly after the window is closed or Quit
  (Ctrl + Q) is chosen: left running, the render thread raced the interpreter's exit, which
  calls ``glfwTerminate``, and the process hung or crashed there.

Frames and units: world frame; metres; the camera's azimuth and elevation in degrees (MuJoCo's
convention: azimuth about the world z axis from +x, elevation negative looking down).
"""

from __future__ import annotations

import math
import textwrap
import threading
import time
from collections.abc import Iterable, Sequence
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from hybrid_env.errors import HybridEnvError
from hybrid_env.scene import ROBOT_PREFIX

VIEW_AZIMUTH = 160.0
"""Azimuth (degrees) of the framing view: from the front right of the table, as the scene's
``front`` camera."""
VIEW_ELEVATION = -22.0
"""Elevation (degrees) of the framing view: looking down on the table."""
VIEW_MARGIN = 1.1
"""Factor on the nearest distance at which the framed points fill the view."""
VIEW_ASPECT = 1.5
"""Width over height of the window the view is framed for (the viewer's window, two thirds of
the screen, is wider on the usual 16:10 and 16:9 screens)."""
VIEW_PADDING = 0.2
"""Room (m) left around each framed point (a body's origin or a site) for its geometry."""
MIN_VIEW_DISTANCE = 1.0
"""Nearest distance (m) of the framing view (a scene with nothing but the arm)."""
FRAMED_BODY_PREFIXES: tuple[str, ...] = (ROBOT_PREFIX, "block_")
"""Name prefixes of the bodies the view frames: the arm with its gripper, and the blocks."""
FRAMED_SITES: tuple[str, ...] = ("feeder", "assembly_site")
"""Names of the sites the view frames: the feeder and the assembly site."""
CLOSE_TIMEOUT = 10.0
"""How long (s) :meth:`DeskViewer.close` waits for the viewer's threads to end."""
OVERLAY_FONT = int(mujoco.mjtFont.mjFONT_NORMAL)
"""Font of the overlay (the viewer's normal font, at its scale)."""
KEYS_CORNER = int(mujoco.mjtGridPos.mjGRID_TOPLEFT)
"""Corner of the window where the keys are shown."""
STATE_CORNER = int(mujoco.mjtGridPos.mjGRID_BOTTOMLEFT)
"""Corner of the window where the state lines are shown."""
STATE_WIDTH = 80
"""Longest line (characters) of the state box; longer lines are wrapped."""
QUIT_KEYS = ("close the window", "Ctrl + Q")
"""What quits every viewer: the window's close button or the viewer's Quit shortcut."""
VIEWER_KEYS: tuple[tuple[str, str], ...] = (
    ("Left drag / right drag / scroll", "orbit / pan / zoom the view"),
    ("Tab / Shift + Tab", "show the left / right panel"),
    (" or ".join(QUIT_KEYS), "quit"),
)
"""The viewer's own keys shown in every overlay, (keys, what they do)."""
DRAG_KEYS: tuple[tuple[str, str], ...] = (
    ("Double-click a link", "select it"),
    ("Ctrl + right drag", "pull the selected link"),
    ("Ctrl + left drag", "twist it"),
)
"""The viewer's perturbation keys, shown by the viewers where the arm is dragged."""


class ViewerError(HybridEnvError, RuntimeError):
    """The viewer did not close: its threads were still running after :data:`CLOSE_TIMEOUT`."""


@dataclass(frozen=True)
class CameraView:
    """A free camera's pose around the point it looks at.

    Attributes:
        lookat: the point looked at (m, world).
        distance: distance (m) from the camera to ``lookat``.
        azimuth: azimuth (degrees) about the world z axis.
        elevation: elevation (degrees), negative looking down.
    """

    lookat: np.ndarray
    distance: float
    azimuth: float
    elevation: float

    def apply(self, camera: mujoco.MjvCamera) -> None:
        """Make ``camera`` a free camera with this pose."""
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.lookat[:] = self.lookat
        camera.distance = self.distance
        camera.azimuth = self.azimuth
        camera.elevation = self.elevation


def framed_points(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """World positions (N, 3), m, of what the view frames: the bodies named with
    :data:`FRAMED_BODY_PREFIXES` and the sites :data:`FRAMED_SITES` (``data`` after
    ``mj_forward``); the model's centre if it has none of them."""
    bodies = [i for i in range(model.nbody) if model.body(i).name.startswith(FRAMED_BODY_PREFIXES)]
    sites = [i for i in range(model.nsite) if model.site(i).name in FRAMED_SITES]
    points = np.concatenate([data.xpos[bodies], data.site_xpos[sites]])
    return points if len(points) else np.array(model.stat.center, ndmin=2)


def work_cell_view(
    model: mujoco.MjModel, data: mujoco.MjData, aspect: float = VIEW_ASPECT
) -> CameraView:
    """The view that frames the arm and the work cell (see the module documentation).

    It looks at the centre of the bounding box of :func:`framed_points` from
    :data:`VIEW_AZIMUTH` and :data:`VIEW_ELEVATION`, from the nearest distance at which every
    point lies inside the model's field of view in a window of ``aspect``, times
    :data:`VIEW_MARGIN`: a point at ``x`` right, ``y`` up and ``z`` ahead of the point looked
    at (m) needs ``distance >= (|y| + p) / tan(fovy / 2) - z`` and
    ``(|x| + p) / (aspect tan(fovy / 2)) - z``, with :data:`VIEW_PADDING` ``p``.

    Args:
        model: the work cell's model (its ``vis.global_.fovy``, degrees, is the viewer's).
        data: its data, positions computed (``mj_forward``).
        aspect: the window's width over its height.
    """
    points = framed_points(model, data)
    centre = (points.min(axis=0) + points.max(axis=0)) / 2.0
    azimuth, elevation = math.radians(VIEW_AZIMUTH), math.radians(VIEW_ELEVATION)
    ahead = np.array(
        [
            math.cos(elevation) * math.cos(azimuth),
            math.cos(elevation) * math.sin(azimuth),
            math.sin(elevation),
        ]
    )
    right = np.cross(ahead, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, ahead)
    offsets = points - centre
    tan_half = math.tan(math.radians(float(model.vis.global_.fovy)) / 2.0)
    depth = offsets @ ahead
    needed = np.maximum(
        (np.abs(offsets @ up) + VIEW_PADDING) / tan_half,
        (np.abs(offsets @ right) + VIEW_PADDING) / (aspect * tan_half),
    )
    distance = max(VIEW_MARGIN * float(np.max(needed - depth)), MIN_VIEW_DISTANCE)
    return CameraView(centre, distance, VIEW_AZIMUTH, VIEW_ELEVATION)


@dataclass(frozen=True)
class KeyBinding:
    """A key of a program's viewer.

    Attributes:
        codes: the GLFW key codes the viewer's key callback receives for it (Enter and keypad
            Enter are one key to the user).
        label: the key as shown on screen (e.g. ``"Enter"``).
        action: what it does, as shown on screen.
    """

    codes: tuple[int, ...]
    label: str
    action: str


def overlay_texts(
    title: str,
    bindings: Sequence[KeyBinding],
    state: Sequence[str],
    *,
    drag: bool = False,
) -> list[tuple[int, int, str, str]]:
    """The overlay as :meth:`mujoco.viewer.Handle.set_texts` takes it (ASCII text: the viewer's
    font has no other characters).

    Args:
        title: the program, the first line of the keys box.
        bindings: the program's keys, listed first.
        state: the state lines, shown in the bottom left corner (none: no box), each wrapped
            at :data:`STATE_WIDTH` characters.
        drag: also list :data:`DRAG_KEYS` (the arm is dragged in this viewer).

    Returns:
        ``(font, corner, left column, right column)`` per box: the keys box, then the state box.
    """
    rows = [(title, ""), *((b.label, b.action) for b in bindings)]
    rows += [*(DRAG_KEYS if drag else ()), *VIEWER_KEYS]
    texts = [
        (
            OVERLAY_FONT,
            KEYS_CORNER,
            "\n".join(key for key, _ in rows),
            "\n".join(action for _, action in rows),
        )
    ]
    lines = [part for line in state for part in textwrap.wrap(line, STATE_WIDTH) or [""]]
    if lines:
        texts.append((OVERLAY_FONT, STATE_CORNER, "\n".join(lines), ""))
    return texts


class KeyPresses:
    """The program's keys pressed in the viewer, collected for the program's loop.

    An instance is the viewer's key callback: the viewer calls it on its own thread with each
    key's GLFW code; :meth:`take` hands the bound ones pressed since the last call to the loop.

    Args:
        codes: the GLFW key codes to collect; others are ignored (the viewer handles them).
    """

    def __init__(self, codes: Iterable[int]) -> None:
        self._codes = frozenset(codes)
        self._pressed: list[int] = []
        self._lock = threading.Lock()

    def __call__(self, code: int) -> None:
        """Record a key press (the viewer's key callback)."""
        if code in self._codes:
            with self._lock:
                self._pressed.append(code)

    def take(self) -> list[int]:
        """The collected key codes, oldest first; the collection starts again empty."""
        with self._lock:
            pressed, self._pressed = self._pressed, []
        return pressed


class FramePacer:
    """Paces a viewer's loop to real time: :meth:`wait` returns one period after the last.

    A loop that fell more than a period behind starts again from now rather than rushing to
    catch up.

    Args:
        period: the frame period (s).
    """

    def __init__(self, period: float) -> None:
        self.period = period
        self._deadline: float | None = None

    def wait(self) -> None:
        """Sleep until one period after the previous call's deadline."""
        now = time.perf_counter()
        if self._deadline is None or now > self._deadline + self.period:
            self._deadline = now
        self._deadline += self.period
        time.sleep(max(0.0, self._deadline - time.perf_counter()))


class DeskViewer:
    """The passive MuJoCo viewer framed on the work cell, with an overlay (module docs).

    Use it as a context manager (or :meth:`open` and :meth:`close`): the window opens on
    entering and is closed, its threads joined, on leaving. The program steps ``data`` under
    :meth:`lock`, calls :meth:`sync` once per frame while :meth:`is_running`, takes its keys
    with :meth:`pressed` and shows its state with :meth:`show`.

    Args:
        model: the model shown.
        data: its data, shown live.
        title: the program, shown above its keys.
        bindings: the program's keys.
        drag: the arm is dragged in this viewer (its keys are listed).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        *,
        title: str,
        bindings: Sequence[KeyBinding] = (),
        drag: bool = False,
    ) -> None:
        self.model = model
        self.data = data
        self.title = title
        self.bindings = tuple(bindings)
        self.drag = drag
        self.keys = KeyPresses(code for b in self.bindings for code in b.codes)
        self.state: tuple[str, ...] = ()
        self._handle: Any = None
        self._texts_set = False
        self._threads: list[threading.Thread] = []

    def open(self) -> DeskViewer:
        """Open the window (needs a display), frame the work cell and show the keys."""
        import mujoco.viewer

        before = set(threading.enumerate())
        mujoco.mj_forward(self.model, self.data)
        self._handle = mujoco.viewer.launch_passive(
            self.model,
            self.data,
            key_callback=self.keys,
            show_left_ui=False,
            show_right_ui=False,
        )
        self._threads = [t for t in threading.enumerate() if t not in before]
        with self._handle.lock():
            work_cell_view(self.model, self.data).apply(self._handle.cam)
        self.show(*self.state)
        return self

    def __enter__(self) -> DeskViewer:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def is_running(self) -> bool:
        """Whether the window is open (not closed by the user, nor quit)."""
        return self._handle is not None and bool(self._handle.is_running())

    def lock(self) -> AbstractContextManager[Any]:
        """The viewer's lock, to hold while changing ``data`` (a no-op once closed)."""
        return self._handle.lock() if self._handle is not None else nullcontext()

    def sync(self) -> None:
        """Show the current ``data`` in the window."""
        if self._handle is not None:
            self._handle.sync()

    def pressed(self) -> list[int]:
        """The program's key codes pressed since the last call, oldest first."""
        return self.keys.take()

    def show(self, *state: str) -> None:
        """Show ``state`` (lines) in the bottom left corner, under the keys.

        The window is only told when the lines change: the viewer takes new text once per
        rendered frame, and a second call before that blocks until it has (a whole frame of a
        software renderer).
        """
        if self._handle is not None and (state != self.state or not self._texts_set):
            self._handle.set_texts(overlay_texts(self.title, self.bindings, state, drag=self.drag))
            self._texts_set = True
        self.state = state

    def close(self) -> None:
        """Close the window and wait for the viewer's threads to end.

        Raises:
            ViewerError: a thread still ran after :data:`CLOSE_TIMEOUT` s.
        """
        if self._handle is None:
            return
        self._handle.close()
        self._handle = None
        self._texts_set = False
        deadline = time.monotonic() + CLOSE_TIMEOUT
        for thread in self._threads:
            thread.join(max(0.0, deadline - time.monotonic()))
        stuck = [thread.name for thread in self._threads if thread.is_alive()]
        self._threads = []
        if stuck:
            raise ViewerError(
                f"the viewer's threads {stuck} still ran {CLOSE_TIMEOUT} s after it was closed"
            )
