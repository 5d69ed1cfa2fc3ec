"""Drawing the low-level env's work cell: offscreen images or the interactive MuJoCo viewer."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from hybrid_env.display import require_display
from hybrid_env.envs.arguments import NoDisplayEnvError


class EnvRenderer:
    """Renders an env's model and data; the renderer and the viewer are opened on first use.

    Args:
        model: the env's compiled model.
        data: the env's data (the viewer shows it live).
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model = model
        self.data = data
        self._renderer: mujoco.Renderer | None = None
        self._viewer: Any = None

    def render(self, render_mode: str, width: int, height: int, camera: str) -> np.ndarray | None:
        """Sync the viewer (``"human"``, returns ``None``) or render an image from ``camera``:
        RGB uint8 (H, W, 3) for ``"rgb_array"``, depth float32 (H, W) m for ``"depth_array"``;
        ``width`` and ``height`` (pixels) size the renderer when it is opened."""
        if render_mode == "human":
            return self._render_human()
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, height=height, width=width)
        if render_mode == "depth_array":
            self._renderer.enable_depth_rendering()
        self._renderer.update_scene(self.data, camera=camera)
        return self._renderer.render()

    def close(self) -> None:
        """Release the renderer and the viewer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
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
            from hybrid_env.viewer import DeskViewer

            self._viewer = DeskViewer(self.model, self.data, title="render_mode='human'").open()
        self._viewer.sync()
        return None
