"""Voronoi building blocks: a floor patch partitioned into interlocking convex prisms.

A rectangular patch is partitioned into Voronoi cells of jittered grid seeds
(:class:`scipy.spatial.Voronoi`), clipped exactly to the rectangle by mirroring the seeds across
its four sides. Each cell, shrunk inwards by ``gap`` on every side, extruded to ``height``, is one
block: a convex polyhedron whose mesh (its vertices; MuJoCo takes their convex hull) is generated
at run time. Neighbouring blocks leave a ``2 * gap`` joint between them, so a slot formed by the
blocks around a cell accepts that cell's block only in its own pose (within about
``2 * gap / radius`` radians of yaw).

Frames: the patch frame has its origin at the patch centre on the table surface, z up. A block
frame is its cell's area centroid at half height, axes parallel to the patch frame; a block's
target pose is therefore its cell's centroid with the patch orientation. Lengths in metres.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial import HalfspaceIntersection, Voronoi

from hybrid_env.errors import BlockSpecError

PLA_PRINT_DENSITY = 450.0
"""Effective density (kg/m³) of a 3-D printed PLA block: PLA is ~1240 kg/m³; shells plus ~20 %
infill give roughly a third of that."""

GRASP_PAD_OFFSET = 0.05
"""Distance (m) from the gripper's static pads to its TCP along the closing axis (gripper.xml)."""

GRASP_CLEARANCE = 0.008
"""Gap (m) left between the static pads and the block when the gripper descends; closing the
movable finger then pushes the block this far against the static pads."""

GRASP_TOP_OFFSET = 0.005
"""Depth (m) of the grasping TCP below a block's top face. The pads reach 0.015 m past the TCP
(gripper.xml), so a 4 cm block is held over its upper 2 cm and the fingertips clear slot walls
lower than the block's mid-height."""

MAX_GRASP_WIDTH = 0.12
"""Widest block (m) across its grasp axis that the gripper (0.13 m stroke) takes with margin."""


MAX_OFF_CENTRE = 0.015
"""Farthest (m) the movable finger's contact of an alternative grasp may lie off the static
pads' centre line (a squeeze off that line makes a moment that pivots the block). The designed
grasps of patch seeds 0-99 lie up to 18 mm off it (13 mm or less but for one)."""


@dataclass(frozen=True)
class Grasp:
    """One three-point grasp of a block: the static pads against one side, the movable finger
    against the farthest vertex opposite it.

    Attributes:
        point: (3,) TCP position in the block frame (m) (see :attr:`Block.grasp_point`).
        yaw: yaw (rad) about the block z axis of the grasping gripper (see
            :attr:`Block.grasp_yaw`).
        width: the block's width across the grasp axis (m).
        off_centre: how far (m) the movable finger's contact lies off the pads' centre line.
    """

    point: np.ndarray
    yaw: float
    width: float
    off_centre: float


@dataclass(frozen=True)
class Block:
    """One Voronoi block.

    Attributes:
        index: cell index in the patch.
        polygon: (n, 2) footprint vertices, counter-clockwise, in the block frame (m).
        height: prism height (m).
        centre: (2,) cell centroid in the patch frame (m): the block's target position.
        mass: block mass (kg), from its volume and the print density.
        grasp_point: (3,) TCP position for a grasp in the block frame (m), with the static pads
            :data:`GRASP_CLEARANCE` outside the chosen side and :data:`GRASP_TOP_OFFSET` below
            the block's top face, so the fingertips stay above the fixed cells of the slot.
        grasp_yaw: yaw (rad) about the block z axis of the grasping gripper: the gripper frame
            is ``Rz(grasp_yaw) · Rx(π)`` in the block frame (approach from above, the closing
            axis along the inward normal of the block's narrowest side).
        grasp_width: the block's width across the grasp axis (m).
        grasps: the block's three-point grasps, best first (the order of :func:`_grasps`):
            the designed grasp, then the alternatives on sides where both static pads fit, the
            block is at most :data:`MAX_GRASP_WIDTH` wide and the movable finger lies at most
            :data:`MAX_OFF_CENTRE` off the pads' centre line. A robot whose wrist cannot turn
            to the designed grasp takes an alternative (:meth:`with_grasp`); the grasp fields
            above are the one taken.
    """

    index: int
    polygon: np.ndarray
    height: float
    centre: np.ndarray
    mass: float
    grasp_point: np.ndarray
    grasp_yaw: float
    grasp_width: float
    grasps: tuple[Grasp, ...] = ()

    def with_grasp(self, index: int) -> Block:
        """This block taken with its grasp ``grasps[index]`` (0: the designed one).

        Raises:
            BlockSpecError: ``index`` is not that of one of its grasps.
        """
        if (
            isinstance(index, bool)
            or not isinstance(index, int)
            or not 0 <= index < len(self.grasps)
        ):
            raise BlockSpecError(
                f"block {self.index} has grasps 0 to {len(self.grasps) - 1}, got {index!r}"
            )
        grasp = self.grasps[index]
        return replace(
            self, grasp_point=grasp.point.copy(), grasp_yaw=grasp.yaw, grasp_width=grasp.width
        )

    @property
    def vertices(self) -> np.ndarray:
        """(2n, 3) prism vertices in the block frame (m): the mesh MuJoCo hulls."""
        return prism_vertices(self.polygon, self.height)

    @property
    def diameter(self) -> float:
        """Largest distance between two footprint vertices (m): how far the block is across."""
        diff = self.polygon[:, None, :] - self.polygon[None, :, :]
        return float(np.max(np.linalg.norm(diff, axis=-1)))

    @property
    def area(self) -> float:
        """Footprint area (m²)."""
        return polygon_area(self.polygon)


@dataclass(frozen=True)
class BlockPatch:
    """A patch of Voronoi blocks and the order in which the robot places some of them.

    Attributes:
        seed: the generating seed.
        size: (2,) patch extent along the patch x and y axes (m).
        blocks: every cell's block, by cell index.
        targets: indices of the cells the robot places, in placement order; the other cells are
            fixed parts of the assembly site and form the slots.
        gap: inward shrink of every cell (m); neighbours are ``2 * gap`` apart.
        slot_depth: height (m) of the fixed cells, i.e. the depth of the slots they form; lower
            than the blocks so the fingers that hold a block clear them.
    """

    seed: int
    size: np.ndarray
    blocks: tuple[Block, ...]
    targets: tuple[int, ...]
    gap: float
    slot_depth: float

    @property
    def fixed(self) -> tuple[int, ...]:
        """Indices of the cells that are fixed parts of the assembly site."""
        return tuple(i for i in range(len(self.blocks)) if i not in self.targets)


def prism_vertices(polygon: np.ndarray, height: float) -> np.ndarray:
    """(2n, 3) vertices (m) of ``polygon`` extruded to ``height``, centred on z = 0."""
    n = len(polygon)
    bottom = np.column_stack([polygon, np.full(n, -height / 2.0)])
    top = np.column_stack([polygon, np.full(n, height / 2.0)])
    return np.vstack([bottom, top])


def polygon_area(polygon: np.ndarray) -> float:
    """Signed area (m²) of a polygon, positive for counter-clockwise vertices."""
    x, y = polygon[:, 0], polygon[:, 1]
    return float(0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def polygon_centroid(polygon: np.ndarray) -> np.ndarray:
    """Area centroid (2,) of a simple polygon (m)."""
    x, y = polygon[:, 0], polygon[:, 1]
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    area = 0.5 * np.sum(cross)
    cx = np.sum((x + np.roll(x, -1)) * cross) / (6.0 * area)
    cy = np.sum((y + np.roll(y, -1)) * cross) / (6.0 * area)
    return np.array([cx, cy])


def shrink_convex(polygon: np.ndarray, distance: float) -> np.ndarray:
    """Offset every edge of a convex counter-clockwise polygon inwards by ``distance`` (m).

    The result is the intersection of the offset half-planes
    (:class:`scipy.spatial.HalfspaceIntersection`), so edges shorter than the offset vanish
    correctly. Returns counter-clockwise vertices without duplicates.
    """
    edges = np.roll(polygon, -1, axis=0) - polygon
    inward = np.column_stack([-edges[:, 1], edges[:, 0]])
    inward /= np.linalg.norm(inward, axis=1, keepdims=True)
    # half-plane inward·x >= inward·p + distance, written as A x + b <= 0
    halfspaces = np.column_stack([-inward, np.einsum("ij,ij->i", inward, polygon) + distance])
    interior = polygon_centroid(polygon)
    vertices = HalfspaceIntersection(halfspaces, interior).intersections
    vertices = np.unique(np.round(vertices, 12), axis=0)
    keep = np.ones(len(vertices), dtype=bool)
    for i in range(len(vertices)):
        if keep[i]:
            close = np.linalg.norm(vertices[i + 1 :] - vertices[i], axis=1) < 1e-9
            keep[i + 1 :][close] = False
    vertices = vertices[keep]
    centre = vertices.mean(axis=0)
    order = np.argsort(np.arctan2(vertices[:, 1] - centre[1], vertices[:, 0] - centre[0]))
    return vertices[order]


def _bounded_voronoi(points: np.ndarray, size: np.ndarray) -> list[np.ndarray]:
    """Voronoi cells of ``points`` clipped to the rectangle [-size/2, size/2] (CCW polygons)."""
    half = size / 2.0
    mirrored = [points]
    for axis in (0, 1):
        for side in (-1.0, 1.0):
            reflected = points.copy()
            reflected[:, axis] = 2.0 * side * half[axis] - reflected[:, axis]
            mirrored.append(reflected)
    vor = Voronoi(np.vstack(mirrored))
    cells = []
    for k in range(len(points)):
        region = vor.regions[vor.point_region[k]]
        polygon = vor.vertices[region]
        centre = polygon.mean(axis=0)
        order = np.argsort(np.arctan2(polygon[:, 1] - centre[1], polygon[:, 0] - centre[0]))
        cells.append(np.clip(polygon[order], -half, half))
    return cells


STATIC_PAD_SPAN = 0.025
"""Distance (m) of each static pad centre from the gripper's x = 0 plane (gripper.xml)."""


def _grasps(polygon: np.ndarray) -> list[tuple[np.ndarray, float, float, float]]:
    """The grasps of a block, best first: TCP point (2,) in the block frame, gripper yaw (rad),
    width (m), off-centre distance (m) each.

    The static pads go against one side of the block and the movable finger against the
    farthest vertex opposite it. A side qualifies if both static pads fit on it and the block
    is at most :data:`MAX_GRASP_WIDTH` wide across it; the qualifying sides are ranked by how far
    the movable finger's contact lies off the pads' centre line (so the squeeze makes no moment
    that pivots the block), then by the width. The first is the block's grasp; the others
    within :data:`MAX_OFF_CENTRE` are its alternatives. Without a qualifying side the narrowest
    side is the only grasp.
    """
    edges = np.roll(polygon, -1, axis=0) - polygon
    lengths = np.linalg.norm(edges, axis=1)
    along = edges / lengths[:, None]
    inward = np.column_stack([-along[:, 1], along[:, 0]])
    rel = polygon[None, :, :] - polygon[:, None, :]
    depth = np.einsum("ijk,ik->ij", rel, inward)
    far = np.argmax(depth, axis=1)
    widths = depth[np.arange(len(polygon)), far]
    far_along = np.einsum("ik,ik->i", rel[np.arange(len(polygon)), far], along)
    margin = STATIC_PAD_SPAN + 0.004
    fits = (lengths >= 2.0 * margin) & (widths <= MAX_GRASP_WIDTH)
    centre_along = np.where(fits, np.clip(far_along, margin, lengths - margin), lengths / 2.0)
    if fits.any():
        score = np.where(fits, np.abs(far_along - centre_along) + 0.1 * widths, np.inf)
    else:
        score = widths
    off_centre = np.abs(far_along - centre_along)
    best = int(np.argmin(score))
    others = [
        int(i)
        for i in np.argsort(score, kind="stable")
        if i != best and fits[i] and off_centre[i] <= MAX_OFF_CENTRE
    ]
    grasps = []
    for i in (best, *others):
        normal = inward[i]
        point = (
            polygon[i] + centre_along[i] * along[i] + (GRASP_PAD_OFFSET - GRASP_CLEARANCE) * normal
        )
        # gripper y axis (closing direction) = Rz(yaw) · (0, -1) must equal the inward normal
        yaw = float(np.arctan2(normal[0], -normal[1]))
        grasps.append((point, yaw, float(widths[i]), float(off_centre[i])))
    return grasps


def make_patch(
    seed: int,
    n_blocks: int = 1,
    *,
    rows: int = 3,
    cols: int = 3,
    cell_size: float = 0.09,
    height: float = 0.04,
    gap: float = 0.0015,
    slot_depth: float = 0.016,
    density: float = PLA_PRINT_DENSITY,
    jitter: float = 0.3,
) -> BlockPatch:
    """Generate a Voronoi block patch, deterministic for ``seed``.

    Args:
        seed: a non-negative integer.
        n_blocks: how many cells the robot places (1 to ``rows * cols // 2``); the centre cell
            first, then its nearest neighbours, so every slot is bounded by fixed cells.
        rows, cols: the grid of Voronoi seeds (each at least 3).
        cell_size: grid pitch (m); blocks come out about this size across their narrow side.
        height: block height (m).
        gap: inward shrink of every cell (m).
        slot_depth: height of the fixed cells (m), at most ``height - 0.02`` so the fingertips
            (at least 0.02 m above the table with a block in its slot) clear them.
        density: block density (kg/m³).
        jitter: seed displacement as a fraction of ``cell_size`` (0 to 0.45).

    Raises:
        BlockSpecError: a parameter outside its accepted range.
    """
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise BlockSpecError(f"block seed must be a non-negative integer, got {seed!r}")
    if rows < 3 or cols < 3:
        raise BlockSpecError(f"rows and cols must each be at least 3, got {rows} x {cols}")
    max_blocks = rows * cols // 2
    if isinstance(n_blocks, bool) or not isinstance(n_blocks, int | np.integer):
        raise BlockSpecError(
            f"n_blocks must be an integer from 1 to {max_blocks}, got {n_blocks!r}"
        )
    if not 1 <= n_blocks <= max_blocks:
        raise BlockSpecError(f"n_blocks must be from 1 to {max_blocks}, got {n_blocks}")
    if not 0.05 <= cell_size <= 0.2 or not 0.01 <= height <= 0.1:
        raise BlockSpecError(
            f"cell_size must be in [0.05, 0.2] m and height in [0.01, 0.1] m, "
            f"got {cell_size} and {height}"
        )
    if not 0.005 <= slot_depth <= height - 0.02:
        raise BlockSpecError(
            f"slot_depth must be in [0.005, height - 0.02] = [0.005, {height - 0.02:.3f}] m, "
            f"got {slot_depth}"
        )
    if not 0.0 <= gap <= 0.01 or not 0.0 <= jitter <= 0.45 or density <= 0.0:
        raise BlockSpecError(
            f"gap must be in [0, 0.01] m, jitter in [0, 0.45], density > 0; "
            f"got {gap}, {jitter}, {density}"
        )
    rng = np.random.default_rng(int(seed))
    size = np.array([cols * cell_size, rows * cell_size])
    grid = np.array(
        [[(c + 0.5) * cell_size, (r + 0.5) * cell_size] for r in range(rows) for c in range(cols)]
    )
    grid -= size / 2.0
    for _ in range(100):
        points = grid + rng.uniform(-jitter, jitter, grid.shape) * cell_size
        cells = [shrink_convex(cell, gap) for cell in _bounded_voronoi(points, size)]
        grasps = [_grasps(cell - polygon_centroid(cell)) for cell in cells]
        if all(options[0][2] <= MAX_GRASP_WIDTH for options in grasps):
            break
    else:
        raise BlockSpecError(f"no patch with graspable blocks found for seed {seed}")
    blocks = []
    for index, cell in enumerate(cells):
        centre = polygon_centroid(cell)
        polygon = cell - centre
        grasp_z = height / 2.0 - GRASP_TOP_OFFSET
        candidates = tuple(
            Grasp(np.array([*xy, grasp_z]), yaw, width, off_centre)
            for xy, yaw, width, off_centre in grasps[index]
        )
        point, yaw, width = candidates[0].point, candidates[0].yaw, candidates[0].width
        blocks.append(
            Block(
                index=index,
                polygon=polygon,
                height=height,
                centre=centre,
                mass=polygon_area(polygon) * height * density,
                grasp_point=point.copy(),
                grasp_yaw=yaw,
                grasp_width=width,
                grasps=candidates,
            )
        )
    centre_index = (rows // 2) * cols + cols // 2
    by_distance = np.argsort(np.linalg.norm(points - points[centre_index], axis=1), kind="stable")
    return BlockPatch(
        seed=int(seed),
        size=size,
        blocks=tuple(blocks),
        targets=tuple(int(i) for i in by_distance[:n_blocks]),
        gap=gap,
        slot_depth=slot_depth,
    )
