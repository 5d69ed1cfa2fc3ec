"""The block and slot estimator: positions (and yaws) from one depth image and the camera's
nominal calibration, never from the simulator's state.

What it uses besides the image is what the robot legitimately knows: the patch generator's
block shapes and slot layout, and the work cell's nominal layout (feeder and assembly-site
positions and yaws, not their offsets in an episode). Per image:

1. The table plane (:mod:`.plane`), which corrects the camera's height and tilt.
2. Heights above the table of the pixels in a window around where the object is expected,
   median-filtered (OpenCV ``medianBlur``), segmented into bands: a block's top face
   ``height ± TOP_BAND``, the fixed cells ``slot_depth ± CELL_BAND``; each pixel is placed in
   the world at its own filtered height.
3. Connected components (OpenCV) of a band, filtered by the top face's known area; found on
   every other pixel, then measured at full resolution in a window around the one chosen.
4. The block: the front one of the feeder queue (the largest world x) or the one nearest to
   where it was last seen; its position is the top face's centroid (pixels back-projected onto
   the face's plane) at the measured top height minus half the known height; its yaw the known
   footprint fitted to the face's outline (:mod:`.outline`).
5. The slot: the assembly site's outer square, OpenCV ``minAreaRect`` of the fixed cells and
   placed blocks; its yaw taken within 45° of the nominal one (the square's symmetry); the slot
   is the known cell centre in that frame.

Every failure raises :class:`~hybrid_env.perception.errors.ObjectNotSeenError` with the reason;
:class:`~hybrid_env.perception.errors.ObjectOccludedError` when the object is hidden where it
is expected (something higher over it, only part of it visible).
Frames and units: world frame, metres, radians; yaw about the world z axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from hybrid_env.blocks import BlockPatch
from hybrid_env.perception.camera.model import CameraModel
from hybrid_env.perception.camera.outline import PolygonFit
from hybrid_env.perception.camera.plane import TablePlane, fit_table_plane
from hybrid_env.perception.errors import ObjectNotSeenError, ObjectOccludedError
from hybrid_env.scene import TABLE_TOP, SceneConfig

SEARCH_RADIUS = 0.45
"""How far (m) from its nominal position a feeder block or the assembly site is looked for."""
NEAR_RADIUS = 0.08
"""How far (m) from where it was last seen a block is looked for."""
TOP_BAND = 0.004
"""Half-width (m) of the height band of a block's top face."""
CELL_BAND = 0.004
"""Half-width (m) of the height band of the fixed cells' top faces."""
COARSE_STRIDE = 2
"""Objects are found at every this-many-th pixel, then measured at full resolution."""
MEDIAN_KERNEL = 5
"""Size (pixels) of the median filter of the heights (3 on the coarse image)."""
FINE_MARGIN = 6
"""Margin (pixels) around a found object of its full-resolution window."""
MIN_VISIBLE = 0.75
"""Smallest fraction of a top face's area that must be seen."""
MAX_AREA_RATIO = 1.3
"""Largest seen area of a top face, as a multiple of its known area."""
SIDE_TOLERANCE = 0.015
"""Largest error (m) of a side of the assembly site's measured outer square."""
MIN_PIECE = 0.1
"""Smallest connected piece of a top face that is considered, as a fraction of its area."""
OUTLINE_TOLERANCE = 0.01
"""RMS outline distance (m) at which the yaw fit's confidence reaches zero."""
ABOVE_MARGIN = 0.02
"""Pixels this much (m) higher than the object's top count as something above it."""
OCCLUDED_FRACTION = 0.1
"""Fraction of a window's pixels above the object beyond which it is reported occluded."""


@dataclass(frozen=True)
class Estimate:
    """An estimated block or slot.

    Attributes:
        position: (3,) the block frame's (or the slot's) position (m, world).
        yaw: yaw (rad) about the world z axis; NaN when not estimated.
        confidence: in [0, 1]: the fraction of the top face (of the fixed cells, for a slot)
            seen, times the outline fit's quality when the yaw was estimated.
    """

    position: np.ndarray
    yaw: float
    confidence: float


def _wrap(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))


def _outline(inside: np.ndarray) -> np.ndarray:
    """The mask of the pixels on the outer contour of the largest piece of ``inside``."""
    contours, _ = cv2.findContours(
        inside.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE
    )
    pixels = max(contours, key=len)[:, 0, :]
    edge = np.zeros_like(inside)
    edge[pixels[:, 1], pixels[:, 0]] = True
    return edge


class Estimator:
    """Estimates blocks and slots from depth images of one calibrated camera.

    Args:
        camera: the camera's calibration (the nominal pose is used, never the mount error).
        config: the work cell's nominal layout (feeder and assembly positions and yaws).
        patch: the block patch (shapes, slots, heights) from the patch generator.
    """

    def __init__(self, camera: CameraModel, config: SceneConfig, patch: BlockPatch) -> None:
        self.camera = camera
        self.config = config
        self.patch = patch
        self.fits = {k: PolygonFit(patch.blocks[i].polygon) for k, i in enumerate(patch.targets)}
        self.areas = {k: patch.blocks[i].area for k, i in enumerate(patch.targets)}
        self.fixed_area = sum(patch.blocks[i].area for i in patch.fixed)

    def view(self, depth: np.ndarray) -> View:
        """One depth image (m, 0 invalid), its table plane fitted.

        Raises:
            ObjectNotSeenError: the table is not seen.
        """
        return View(self, depth, fit_table_plane(depth, self.camera))


Window = tuple[slice, slice]
"""Rows and columns (with a stride) of an image."""


class View:
    """One depth image analysed: the table plane, and the estimates of its objects.

    Args:
        estimator: the estimator (calibration and knowledge).
        depth: the depth image (m, 0 invalid).
        plane: its table plane.
    """

    def __init__(self, estimator: Estimator, depth: np.ndarray, plane: TablePlane) -> None:
        self.estimator = estimator
        self.depth = depth
        self.plane = plane

    def _window(self, centre: np.ndarray, radius: float, name: str) -> Window:
        """The coarse window of the image around the table point ``centre`` (x, y) (m).

        Raises:
            ObjectNotSeenError: ``centre`` is out of the image.
        """
        camera = self.estimator.camera
        middle = camera.project(np.array([*centre, TABLE_TOP]), self.plane.pose)
        if not (0 <= middle[0] < camera.width and 0 <= middle[1] < camera.height):
            raise ObjectNotSeenError(
                f"{name}: ({centre[0]:.3f}, {centre[1]:.3f}) m is out of the camera's view"
            )
        corners = [
            [centre[0] + a, centre[1] + b, TABLE_TOP]
            for a in (-radius, radius)
            for b in (-radius, radius)
        ]
        pixels = camera.project(np.array(corners), self.plane.pose)
        return self._clip(pixels.min(axis=0), pixels.max(axis=0), COARSE_STRIDE)

    def _clip(self, low: np.ndarray, high: np.ndarray, stride: int) -> Window:
        camera = self.estimator.camera
        low = np.clip(np.floor(low).astype(int), 0, None)
        high = np.minimum(np.ceil(high).astype(int) + 1, [camera.width, camera.height])
        return slice(low[1], high[1], stride), slice(low[0], high[0], stride)

    def _fine(self, window: Window, inside: np.ndarray) -> Window:
        """The full-resolution window around the pixels ``inside`` of a coarse ``window``."""
        rows, columns = np.nonzero(inside)
        step = window[0].step
        low = np.array([columns.min(), rows.min()]) * step + [window[1].start, window[0].start]
        high = np.array([columns.max(), rows.max()]) * step + [window[1].start, window[0].start]
        return self._clip(low - FINE_MARGIN, high + FINE_MARGIN, 1)

    def _heights(self, window: Window) -> tuple[np.ndarray, np.ndarray]:
        """Raw (NaN invalid) and median-filtered heights (m) above the table in ``window``."""
        raw = self.plane.heights(self.depth[window], self.estimator.camera.rays[window])
        filled = np.nan_to_num(raw, nan=-1.0).astype(np.float32)
        kernel = MEDIAN_KERNEL if window[0].step == 1 else 3
        return raw, cv2.medianBlur(filled, kernel)

    def _pixel_area(self, height: float, window: Window) -> float:
        """Area (m²) of one pixel of ``window`` near the optical axis on a plane ``height`` (m)
        above the table: (s D / f)² / cos³ of the camera's tilt, with D the plane's distance
        from the camera and s the window's stride."""
        distance = self.plane.offset - height
        scale = window[0].step / self.estimator.camera.focal
        return (distance * scale) ** 2 / abs(float(self.plane.normal[2])) ** 3

    def _world(self, window: Window, inside: np.ndarray, heights: np.ndarray) -> np.ndarray:
        """World points (n, 3) (m) of the pixels ``inside`` ``window`` at their ``heights``."""
        return self.plane.to_world(self.estimator.camera.rays[window][inside], heights[inside])

    def block(self, k: int, near: np.ndarray | None = None, yaw: bool = False) -> Estimate:
        """Placed block ``k``: in the feeder (``near`` None: the front block of the queue near
        the nominal feeder), or near ``near`` (x, y) (m, where it was last seen).

        Raises:
            ObjectNotSeenError: no such top face seen (out of view, hidden, too little of it).
        """
        est = self.estimator
        spec, area = est.patch.blocks[est.patch.targets[k]], est.areas[k]
        centre = np.asarray(est.config.feeder_position if near is None else near[:2], dtype=float)
        radius = SEARCH_RADIUS if near is None else NEAR_RADIUS
        name = f"block {k}"
        window = self._window(centre, radius, name)
        raw, smooth = self._heights(window)
        _, labels, stats, centroids = cv2.connectedComponentsWithStats(
            (np.abs(smooth - spec.height) < TOP_BAND).astype(np.uint8), connectivity=8
        )
        pixel = self._pixel_area(spec.height, window)
        found: list[tuple[np.ndarray, np.ndarray]] = []
        best_visible = 0.0
        for label in np.flatnonzero(stats[:, cv2.CC_STAT_AREA] * pixel > MIN_PIECE * area):
            column, row = centroids[label] * window[0].step + [window[1].start, window[0].start]
            ray = (np.array([column, row]) - [est.camera.cx, est.camera.cy]) / est.camera.focal
            xy = self.plane.to_world(ray, spec.height)[:2]
            visible = stats[label, cv2.CC_STAT_AREA] * pixel / area
            if label == 0 or np.linalg.norm(xy - centre) > radius:
                continue
            best_visible = max(best_visible, min(visible, 1.0))
            if MIN_VISIBLE <= visible <= MAX_AREA_RATIO:
                found.append((xy, labels == label))
        if not found:
            raise self._missing(name, raw, spec.height, best_visible, radius)
        pick = (lambda f: f[0][0]) if near is None else (lambda f: -np.linalg.norm(f[0] - centre))
        window = self._fine(window, max(found, key=pick)[1])
        _, smooth = self._heights(window)
        _, labels, stats, _ = cv2.connectedComponentsWithStats(
            (np.abs(smooth - spec.height) < TOP_BAND).astype(np.uint8), connectivity=8
        )
        label = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        inside = labels == label
        points = self._world(window, inside, smooth)
        xy = points[:, :2].mean(axis=0)
        top = float(np.mean(smooth[inside]))
        position = np.array([*xy, TABLE_TOP + top - spec.height / 2.0])
        seen = stats[label, cv2.CC_STAT_AREA] * self._pixel_area(top, window)
        confidence = min(seen / area, 1.0)
        heading = math.nan
        if yaw:
            outline = self._world(window, _outline(inside), np.full(inside.shape, top))
            heading, rms = est.fits[k].fit(outline[:, :2] - xy)
            confidence *= max(0.0, 1.0 - rms / OUTLINE_TOLERANCE)
        return Estimate(position, heading, confidence)

    def _missing(
        self, name: str, raw: np.ndarray, top: float, visible: float, radius: float
    ) -> ObjectNotSeenError:
        """Why no top face ``top`` (m) high was found in a window of heights ``raw``: hidden
        (:class:`ObjectOccludedError`) or not there."""
        above = float(np.mean(raw > top + ABOVE_MARGIN))
        if above > OCCLUDED_FRACTION:
            return ObjectOccludedError(
                f"{name}: occluded: {above:.0%} of the view around it is higher than its top "
                "face (the arm or the gripper above it)"
            )
        if visible > 0.0:
            return ObjectOccludedError(
                f"{name}: only {visible:.0%} of its top face is visible (at least "
                f"{MIN_VISIBLE:.0%} needed): partly hidden or at the edge of the view"
            )
        return ObjectNotSeenError(
            f"{name}: no top face {top * 1e3:.0f} mm above the table within {radius} m"
        )

    def _site(self, window: Window, height: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The assembly site's pixels in ``window``: its mask (the largest piece of fixed cells
        and placed blocks ``height`` high), the fixed cells' mask and the filtered heights."""
        patch = self.estimator.patch
        _, smooth = self._heights(window)
        cells = np.abs(smooth - patch.slot_depth) < CELL_BAND
        mask = (cells | (np.abs(smooth - height) < TOP_BAND)).astype(np.uint8)
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
        count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        if count < 2:
            return np.zeros_like(cells), cells, smooth
        return labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA])), cells, smooth

    def slot(self, k: int, yaw: bool = False) -> Estimate:
        """The slot of placed block ``k``, from the assembly site's outer square.

        Raises:
            ObjectNotSeenError: the site not seen whole enough (out of view, hidden).
        """
        est = self.estimator
        patch, config = est.patch, est.config
        spec = patch.blocks[patch.targets[k]]
        centre = np.asarray(config.assembly_position, dtype=float)
        half = float(np.linalg.norm(patch.size)) / 2.0
        name = f"slot {k}"
        window = self._window(centre, SEARCH_RADIUS + half, name)
        inside, _, _ = self._site(window, spec.height)
        if not inside.any():
            raise ObjectNotSeenError(f"{name}: no fixed cells of the assembly site in view")
        window = self._fine(window, inside)
        inside, cells, smooth = self._site(window, spec.height)
        points = self._world(window, _outline(inside), smooth)[:, :2]
        (cx, cy), sides, angle = cv2.minAreaRect(points.astype(np.float32))
        expected = patch.size - 2.0 * patch.gap
        error = float(np.max(np.abs(np.sort(sides) - np.sort(expected))))
        if error > SIDE_TOLERANCE:
            raise ObjectOccludedError(
                f"{name}: the assembly site's outline measures {sides[0]:.3f} × {sides[1]:.3f} m, "
                f"expected {expected[0]:.3f} × {expected[1]:.3f} m: partly hidden or out of view"
            )
        heading = min(
            (_wrap(math.radians(angle) + j * math.pi / 2.0) for j in range(4)),
            key=lambda a: abs(_wrap(a - config.assembly_yaw)),
        )
        c, s = math.cos(heading), math.sin(heading)
        offset = np.array(
            [c * spec.centre[0] - s * spec.centre[1], s * spec.centre[0] + c * spec.centre[1]]
        )
        position = np.array([cx + offset[0], cy + offset[1], TABLE_TOP + spec.height / 2.0])
        seen = float((cells & inside).sum()) * self._pixel_area(patch.slot_depth, window)
        seen /= est.fixed_area
        confidence = min(seen, 1.0) * (1.0 - error / SIDE_TOLERANCE)
        return Estimate(position, heading if yaw else math.nan, confidence)
