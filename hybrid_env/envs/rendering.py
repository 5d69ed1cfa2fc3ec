"""Drawing the low-level env's work cell: offscreen images or the interactive MuJoCo viewer.

The viewer (``render_mode="human"``, a :class:`~hybrid_env.viewer.DeskViewer` framed on the work
cell) is paced to the env's ``render_fps`` (:class:`~hybrid_env.viewer.FramePacer`): each frame
waits out the rest of its frame period, so an env stepping faster than real time plays in real
time (a loop that falls more than a frame behind starts its schedule again). Offscreen images
are not paced. The window is opened
on first use, after the display was probed (:func:`hybrid_env.display.require_display`); when
the user closes it, :meth:`EnvRenderer.closed_by_user` says so once and lets the next frame open
a new window.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hybrid_env.display import require_display
from hybrid_env.envs.arguments import NoDisplayEnvError
from hybrid_env.viewer import DeskViewer, FramePacer


class EnvRenderer:
    """Renders an env's model and data; the renderer and the viewer are opened on first use.

    Args:
        model: the env's compiled model.
        data: the env's data (the viewer shows it live).
        fps: frames per second (wall clock) of the viewer.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, fps: float) -> None:
        self.model = model
        self.data = data
        self.frame_period = 1.0 / fps
        self._renderer: mujoco.Renderer | None = None
        self._viewer: DeskViewer | None = None
        self._pacer = FramePacer(self.frame_period)

    def render(self, render_mode: str, width: int, height: int, camera: str) -> np.ndarray | None:
        """Sync the viewer (``"human"``, paced; returns ``None``) or render an image from
        ``camera``: RGB uint8 (H, W, 3) for ``"rgb_array"``, depth float32 (H, W) m for
        ``"depth_array"``; ``width`` and ``height`` (pixels) size the renderer when it is
        opened.

        Raises:
            NoDisplayEnvError: ``"human"`` where no window can be opened.
        """
        if render_mode == "human":
            return self._render_human()
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, height=height, width=width)
        if render_mode == "depth_array":
            self._renderer.enable_depth_rendering()
        self._renderer.update_scene(self.data, camera=camera)
        return self._renderer.render()

    def closed_by_user(self) -> bool:
        """Whether the user closed the viewer's window since the last call; a closed window is
        released, and the next ``"human"`` frame opens a new one."""
        if self._viewer is None or self._viewer.is_running():
            return False
        self._close_viewer()
        return True

    def close(self) -> None:
        """Release the renderer and the viewer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self._close_viewer()

    def _close_viewer(self) -> None:
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    def _render_human(self) -> None:
        if self._viewer is None:
            require_display(
                "render_mode='human'",
                "use render_mode='rgb_array' headless",
                error=NoDisplayEnvError,
            )
            self._viewer = DeskViewer(self.model, self.data, title="render_mode='human'").open()
            self._pacer = FramePacer(self.frame_period)
        if self._viewer.is_running():
            self._viewer.sync()
            self._pacer.wait()
        return None
