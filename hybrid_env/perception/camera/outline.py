"""Fitting a known polygon to the outline of a seen top face: its yaw.

The block's known footprint polygon (from the patch generator) is rasterised once into a
distance field (OpenCV ``distanceTransform`` inside and outside its mask): the distance of a
point to the polygon's boundary. The outline points (world x, y, m) of a seen top face,
centred on the face's centroid, are turned by candidate yaws into the polygon's frame and their
RMS distance looked up: over a coarse grid of yaws, then a fine grid around the best, the
minimum refined by a parabola through the best three.

Units: metres, radians (about the world z axis).
"""

from __future__ import annotations

import cv2
import numpy as np

COARSE_STEP = np.radians(3.0)
"""Step (rad) of the coarse yaw grid over the full turn."""
FINE_STEP = np.radians(0.2)
"""Step (rad) of the fine yaw grid, which spans one coarse step either side of the best."""
FIELD_RESOLUTION = 0.0005
"""Cell size (m) of the polygon's distance field."""
FIELD_MARGIN = 0.02
"""Margin (m) of the distance field around the polygon."""


class PolygonFit:
    """The distance field of one footprint polygon, and yaw fits of outlines to it.

    Args:
        polygon: (k, 2) counter-clockwise vertices (m) around the frame's origin.
    """

    def __init__(self, polygon: np.ndarray) -> None:
        self.origin = polygon.min(axis=0) - FIELD_MARGIN
        size = np.ceil((np.ptp(polygon, axis=0) + 2 * FIELD_MARGIN) / FIELD_RESOLUTION)
        columns, rows = int(size[0]) + 1, int(size[1]) + 1
        mask = np.zeros((rows, columns), np.uint8)
        corners = np.round((polygon - self.origin) / FIELD_RESOLUTION).astype(np.int32)
        cv2.fillPoly(mask, [corners], 1)
        inside = cv2.distanceTransform(mask, cv2.DIST_L2, 5)
        outside = cv2.distanceTransform(1 - mask, cv2.DIST_L2, 5)
        self.field = (inside + outside) * FIELD_RESOLUTION

    def rms(self, outline: np.ndarray, yaws: np.ndarray) -> np.ndarray:
        """RMS distance (m) of ``outline`` (n, 2, m) turned by -``yaws`` (t,) to the polygon's
        boundary; points off the field count at the field's largest distance."""
        c, s = np.cos(yaws)[:, None], np.sin(yaws)[:, None]
        x, y = outline[:, 0], outline[:, 1]
        u = np.round((c * x + s * y - self.origin[0]) / FIELD_RESOLUTION).astype(int)
        v = np.round((-s * x + c * y - self.origin[1]) / FIELD_RESOLUTION).astype(int)
        rows, columns = self.field.shape
        off = (u < 0) | (u >= columns) | (v < 0) | (v >= rows)
        distance = self.field[np.clip(v, 0, rows - 1), np.clip(u, 0, columns - 1)]
        distance = np.where(off, FIELD_MARGIN, distance)
        return np.sqrt(np.mean(distance**2, axis=-1))

    def fit(self, outline: np.ndarray) -> tuple[float, float]:
        """The yaw of the polygon that best fits ``outline`` (n, 2) (m, relative to the seen
        face's centroid).

        Returns:
            The yaw (rad, in (-π, π]) and the RMS distance (m) of the outline points to the
            polygon turned by it.
        """
        coarse = np.arange(-np.pi, np.pi, COARSE_STEP)
        best = coarse[int(np.argmin(self.rms(outline, coarse)))]
        fine = best + np.arange(-COARSE_STEP, COARSE_STEP + FINE_STEP / 2, FINE_STEP)
        rms = self.rms(outline, fine)
        i = int(np.clip(np.argmin(rms), 1, len(fine) - 2))
        curvature = rms[i - 1] - 2.0 * rms[i] + rms[i + 1]
        shift = 0.5 * (rms[i - 1] - rms[i + 1]) / curvature if curvature > 0.0 else 0.0
        yaw = float(fine[i] + np.clip(shift, -1.0, 1.0) * FINE_STEP)
        return float(np.arctan2(np.sin(yaw), np.cos(yaw))), float(rms[i])
