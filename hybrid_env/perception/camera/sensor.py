"""The simulated RGB-D sensor: a MuJoCo rendering of a mounted camera with the depth errors of
an Intel RealSense D435.

Depth-noise model (Intel, "Tuning depth cameras for best performance", white paper rev. 2.x,
and the D400 datasheet):

- RMS depth error ``σ(z) = z² · s / (f · B)`` with the subpixel disparity error
  ``s`` = :data:`SUBPIXEL_RMS` (0.08 px, Intel's typical figure), the focal length ``f`` in
  pixels (0.5 · width / tan(HFOV / 2), 447 px at 848 × 480) and the stereo baseline ``B`` =
  :data:`BASELINE` (50 mm): 3.6 mm at 1 m; drawn independently per pixel.
- Quantisation to the depth unit :data:`DEPTH_UNIT` (1 mm, the D400 default).
- Invalid pixels (depth 0, as the sensor reports them): beyond the range
  [:data:`MIN_DEPTH`, :data:`MAX_DEPTH`]; in the stereo occlusion shadow left of every nearer
  surface (the left imager is the reference), where the disparity steps by more than
  :data:`EDGE_DISPARITY_STEP`; and the invalid band at the image's left edge, ``B · f / z``
  pixels wide, where the right imager does not see.

The renderer shows geometry only (sites hidden), as a real sensor would. Units: metres;
images are rows × columns, row 0 at the top.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hybrid_env.perception.camera.model import CameraModel
from hybrid_env.perception.errors import PerceptionSpecError

BASELINE = 0.050
"""Stereo baseline (m) of the D435."""
SUBPIXEL_RMS = 0.08
"""RMS subpixel disparity error (px): Intel's typical figure for a well-textured scene."""
DEPTH_UNIT = 0.001
"""Depth quantum (m), the D400 default depth unit."""
MIN_DEPTH, MAX_DEPTH = 0.28, 10.0
"""Range (m) of valid depth: the D435's minimum distance at full resolution, its maximum."""
EDGE_DISPARITY_STEP = 0.5
"""Disparity step (px) to the right neighbour beyond which a pixel lies in the occlusion
shadow of a nearer surface."""


@dataclass(frozen=True)
class DepthNoise:
    """The depth-error model of the sensor (see the module documentation).

    Args:
        subpixel: RMS subpixel disparity error (px); 0 turns the random error off.
        baseline: stereo baseline (m).
        depth_unit: depth quantum (m); 0 turns quantisation off.
        invalid_edges: whether occlusion shadows and the left band are invalid.
    """

    subpixel: float = SUBPIXEL_RMS
    baseline: float = BASELINE
    depth_unit: float = DEPTH_UNIT
    invalid_edges: bool = True

    def __post_init__(self) -> None:
        if not (0.0 <= self.subpixel < 1.0 and 0.0 < self.baseline < 1.0):
            raise PerceptionSpecError(
                f"subpixel must be in [0, 1) px and baseline in (0, 1) m, got {self.subpixel}, "
                f"{self.baseline}"
            )
        if not 0.0 <= self.depth_unit <= 0.01:
            raise PerceptionSpecError(f"depth_unit must be in [0, 0.01] m, got {self.depth_unit}")

    def rms(self, depth: np.ndarray, focal: float) -> np.ndarray:
        """RMS depth error (m) at ``depth`` (m) for a focal length of ``focal`` pixels."""
        return depth**2 * self.subpixel / (focal * self.baseline)

    def apply(self, depth: np.ndarray, focal: float, rng: np.random.Generator) -> np.ndarray:
        """The sensor's depth image (float32, m, 0 invalid) of the true planar depth (m)."""
        noisy = depth + rng.standard_normal(depth.shape, dtype=np.float32) * self.rms(depth, focal)
        if self.depth_unit > 0.0:
            noisy = np.round(noisy / self.depth_unit) * self.depth_unit
        invalid = (depth < MIN_DEPTH) | (depth > MAX_DEPTH)
        if self.invalid_edges:
            disparity = focal * self.baseline / np.maximum(depth, MIN_DEPTH)
            invalid[:, :-1] |= disparity[:, 1:] - disparity[:, :-1] > EDGE_DISPARITY_STEP
            band = int(np.ceil(focal * self.baseline / np.median(depth)))
            invalid[:, :band] = True
        return np.where(invalid, 0.0, noisy).astype(np.float32)


@dataclass(frozen=True)
class RGBDImage:
    """One capture of the sensor.

    Attributes:
        depth: (height, width) float32 planar depth (m) along the optical axis, 0 where invalid.
        rgb: (height, width, 3) uint8 colour image, or None when not asked for.
        camera: the camera's calibration (its nominal pose; the mount error is not known).
    """

    depth: np.ndarray
    rgb: np.ndarray | None
    camera: CameraModel


class DepthCamera:
    """A depth camera mounted in a work cell's model: renders its noisy RGB-D images.

    Building it moves the model's camera ``camera.name`` to the actual mount (the nominal pose
    with ``camera.mount_error``) and sets its field of view. The renderer opens on first use.

    Args:
        model: the work cell's compiled model (its camera is moved in place).
        camera: the camera's calibration and mount error.
        noise: the depth-error model.
        shadows: whether the colour image shows shadows (the depth image never depends on
            them; a software renderer spends most of a colour frame on the shadow map).

    Raises:
        PerceptionSpecError: no camera of that name in the model, or an image larger than the
            model's offscreen buffer.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        camera: CameraModel,
        noise: DepthNoise | None = None,
        shadows: bool = True,
    ) -> None:
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera.name) < 0:
            names = [model.camera(i).name for i in range(model.ncam)]
            raise PerceptionSpecError(
                f"no camera {camera.name!r} in the model; cameras: {', '.join(names)}"
            )
        if camera.width > model.vis.global_.offwidth or camera.height > model.vis.global_.offheight:
            raise PerceptionSpecError(
                f"a {camera.width} × {camera.height} image exceeds the model's offscreen buffer "
                f"({model.vis.global_.offwidth} × {model.vis.global_.offheight})"
            )
        self.model = model
        self.camera = camera
        self.noise = noise or DepthNoise()
        index = model.camera(camera.name).id
        model.cam_pos[index], model.cam_quat[index] = camera.mounted_pose()
        model.cam_fovy[index] = camera.fovy
        self._options = mujoco.MjvOption()
        self._options.sitegroup[:] = 0
        self.shadows = shadows
        self._renderer: mujoco.Renderer | None = None

    def render_depth(self, data: mujoco.MjData) -> np.ndarray:
        """The true planar depth (float32, m) from the mounted camera now, without errors."""
        renderer = self._open()
        renderer.enable_depth_rendering()
        renderer.update_scene(data, camera=self.camera.name, scene_option=self._options)
        depth = renderer.render().copy()
        renderer.disable_depth_rendering()
        return depth

    def capture(
        self, data: mujoco.MjData, rng: np.random.Generator, rgb: bool = False
    ) -> RGBDImage:
        """The sensor's images now: the depth with the sensor's errors drawn from ``rng``, and
        the colour image when ``rgb``."""
        depth = self.noise.apply(self.render_depth(data), self.camera.focal, rng)
        colour = None
        if rgb:
            renderer = self._open()
            renderer.update_scene(data, camera=self.camera.name, scene_option=self._options)
            colour = renderer.render().copy()
        return RGBDImage(depth=depth, rgb=colour, camera=self.camera)

    def close(self) -> None:
        """Release the renderer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def _open(self) -> mujoco.Renderer:
        if self._renderer is None:
            self._renderer = mujoco.Renderer(
                self.model, height=self.camera.height, width=self.camera.width
            )
            self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.shadows
        return self._renderer
