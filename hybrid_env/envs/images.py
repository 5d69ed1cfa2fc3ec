"""The ``rgbd`` observation mode: the overhead depth camera's images for visual policies.

With ``observation_mode="rgbd"`` the low-level env's ``Dict`` observation (and so the options
env's) has an :data:`IMAGE_KEY` entry: the overhead D435's colour and noisy depth image
(:class:`~hybrid_env.perception.camera.sensor.DepthCamera`, the camera at its actual mount) as
one ``uint8`` array of shape (height, width, 4), channels last: red, green, blue, then the depth
code of :func:`encode_depth`. Its space is ``Box(0, 255, (height, width, 4), uint8)``, an image
space to Stable-Baselines3 (``is_image_space``), so ``MultiInputPolicy`` gives it a NatureCNN
(transposed to channels first by SB3's ``VecTransposeImage``) and the vectors an MLP.

The images are rendered at the depth stream's aspect ratio (53 : 30, the D435's 848 × 480) at
the smallest size that covers ``image_size`` (:func:`render_size`; 159 × 90 for 84 × 84), so
that the whole field of view (feeder and assembly site) is in view, then resized to
``image_size`` with OpenCV's area interpolation (``INTER_AREA``; the depth averaged over the
valid pixels only, a pixel invalid where fewer than :data:`MIN_VALID_FRACTION` of its area
is). A non-53 : 30 ``image_size`` stretches the image (non-square pixels). The depth noise is
the native stream's per-pixel error (σ = 3.6 mm at 1 m: the subpixel error scaled by the
focal-length ratio); occlusion shadows, the left invalid band and the range limits follow the
small image's geometry. The colour image is rendered without shadows (the software renderer
spends most of a frame on the shadow map).

Each simulated instant gets its own depth noise, drawn from the episode's image seed and the
physics step count, so repeated observations of one instant are identical (and are computed
once) and a faithful copy of the env renders what the original does.

Units: depth in metres (decoded), images rows × columns, row 0 at the top.
"""

from __future__ import annotations

import math

import cv2
import mujoco
import numpy as np
from gymnasium import spaces

from hybrid_env.perception.camera.model import CameraModel
from hybrid_env.perception.camera.sensor import MIN_DEPTH, SUBPIXEL_RMS, DepthCamera, DepthNoise
from hybrid_env.scene.cameras import DEPTH_HEIGHT, DEPTH_WIDTH

IMAGE_KEY = "rgbd"
"""Key of the image in the observation dict."""
IMAGE_SIZE = (84, 84)
"""Default image size (height, width) in pixels (the Atari convention of NatureCNN)."""
CHANNELS = 4
"""Channels of the image: red, green, blue, depth code."""
DEPTH_RANGE = (MIN_DEPTH, 1.3)
"""Depth range (m) of the depth code: the sensor's minimum distance to 30 cm below the table
(the camera is 1 m above it); nearer or farther valid depths saturate."""
DEPTH_LEVELS = 254
"""Number of steps of the depth code over :data:`DEPTH_RANGE` (codes 1 to 255, 4.0 mm each;
0 is an invalid pixel)."""
MIN_VALID_FRACTION = 0.5
"""Fraction of a resized pixel's area that must hold valid depth for it to be valid."""
STREAM_GCD = math.gcd(DEPTH_WIDTH, DEPTH_HEIGHT)
"""Greatest common divisor of the depth stream's width and height (pixels)."""


def render_size(image_size: tuple[int, int]) -> tuple[int, int]:
    """The (height, width) in pixels at which the images are rendered: the smallest multiple
    of the depth stream's aspect ratio (53 : 30) at least ``image_size`` (height, width)."""
    unit_h, unit_w = DEPTH_HEIGHT // STREAM_GCD, DEPTH_WIDTH // STREAM_GCD
    scale = max(math.ceil(image_size[0] / unit_h), math.ceil(image_size[1] / unit_w))
    return unit_h * scale, unit_w * scale


def encode_depth(depth: np.ndarray) -> np.ndarray:
    """The uint8 depth code of ``depth`` (m, 0 where invalid): 0 for invalid pixels, else
    1 + the number of 4.0 mm steps above :data:`DEPTH_RANGE`'s near end, clipped to 1-255."""
    near, far = DEPTH_RANGE
    steps = np.rint((depth - near) * (DEPTH_LEVELS / (far - near)))
    return np.where(depth > 0.0, np.clip(steps, 0, DEPTH_LEVELS) + 1, 0).astype(np.uint8)


def decode_depth(code: np.ndarray) -> np.ndarray:
    """Depth (float32, m, 0 where invalid) of the depth code ``code`` (e.g. ``obs["rgbd"][...,
    3]``); within 2.0 mm of the sensor's depth inside :data:`DEPTH_RANGE`."""
    near, far = DEPTH_RANGE
    metres = near + (code.astype(np.float32) - 1.0) * ((far - near) / DEPTH_LEVELS)
    return np.where(code > 0, metres, 0.0).astype(np.float32)


def resize_depth(depth: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """``depth`` (float32, m, 0 invalid) resized to ``size`` (height, width) by area
    averaging over its valid pixels; 0 where less than :data:`MIN_VALID_FRACTION` is valid."""
    shape = (size[1], size[0])
    valid = (depth > 0.0).astype(np.float32)
    total = cv2.resize(depth, shape, interpolation=cv2.INTER_AREA)
    weight = cv2.resize(valid, shape, interpolation=cv2.INTER_AREA)
    mean = total / np.maximum(weight, np.float32(1e-6))
    return np.where(weight >= MIN_VALID_FRACTION, mean, 0.0).astype(np.float32)


class ImageObserver:
    """The overhead camera's images for the ``rgbd`` observation (see the module docs).

    Building it moves the model's overhead camera to its actual mount (as the camera
    perception does; the field of view stays the depth stream's).

    Args:
        model: the work cell's compiled model.
        image_size: (height, width) of the observed image (pixels).
        mount_error: (6,) the camera's actual mount relative to its calibration: translation
            (m, world) then rotation vector (rad, camera frame).

    Attributes:
        image_size: (height, width) of the observed image (pixels).
        sensor: the depth camera, at :func:`render_size`.
        seed: the episode's image noise seed.
        look_step: the physics step of the last image (-1: none yet in this episode).
        image: the last image, (height, width, 4) uint8.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        image_size: tuple[int, int],
        mount_error: tuple[float, ...] = (0.0,) * 6,
    ) -> None:
        height, width = render_size(image_size)
        camera = CameraModel(width=width, height=height, mount_error=tuple(mount_error))
        native = CameraModel().focal
        noise = DepthNoise(subpixel=SUBPIXEL_RMS * camera.focal / native)
        self.image_size = (int(image_size[0]), int(image_size[1]))
        self.sensor = DepthCamera(model, camera, noise, shadows=False)
        self.seed = 0
        self.look_step = -1
        self.image = np.zeros((*self.image_size, CHANNELS), dtype=np.uint8)

    def space(self) -> spaces.Box:
        """``Box(0, 255, (height, width, 4), uint8)``: the image's space."""
        return spaces.Box(0, 255, (*self.image_size, CHANNELS), np.uint8)

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: draw its image noise seed from ``rng``."""
        self.seed = int(rng.integers(2**31))
        self.look_step = -1

    def observe(self, data: mujoco.MjData) -> np.ndarray:
        """The image (a copy) of the state ``data`` now; rendered once per simulated instant."""
        step = round(data.time / self.sensor.model.opt.timestep)
        if step != self.look_step:
            rng = np.random.default_rng([self.seed, step])
            capture = self.sensor.capture(data, rng, rgb=True)
            assert capture.rgb is not None
            rgb, depth = capture.rgb, capture.depth
            if rgb.shape[:2] != self.image_size:
                rgb = cv2.resize(rgb, self.image_size[::-1], interpolation=cv2.INTER_AREA)
                depth = resize_depth(depth, self.image_size)
            self.image[:] = np.concatenate([rgb, encode_depth(depth)[..., None]], axis=-1)
            self.look_step = step
        return self.image.copy()

    def close(self) -> None:
        """Release the camera's renderer."""
        self.sensor.close()
