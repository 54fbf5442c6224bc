"""Static geometry of a world: the arena walls, axis-aligned boxes, polygons, thin walls, circles
and an occupancy grid.

Everything is in metres (x right, y up). The arena is the rectangle ``bounds`` that the robot
lives inside; obstacles are the shapes the robot must stay out of. The LiDAR (``sim.lidar``)
and the collision test (``StaticGeometry.clearance``) read the same arrays.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from numba import njit

from sim.occupancy_grid import EMPTY_FIELD, EMPTY_PARAMS, OccupancyGrid, grid_clearance

A = np.ndarray
ClearanceArrays = tuple[A, A, A, A, A, A, A]
"""``bounds, boxes, segments, polygon_edges, circles, grid field, grid params``."""


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


class StaticGeometry:
    """The static part of a world, as arrays (all float64, read-only).

    Attributes:
        bounds: (4,) ``xmin ymin xmax ymax`` of the arena; its four walls enclose the robot.
        boxes: (K, 4) axis-aligned rectangles ``xmin ymin xmax ymax``.
        polygons: closed polygons, each (P, 2) vertices.
        walls: open polylines of zero thickness, each (P, 2) vertices.
        circles: (C, 3) discs ``x y radius`` (pillars, Gazebo cylinders).
        grid: an :class:`~sim.occupancy_grid.OccupancyGrid` (a map read from a file), or None.
        segments: (S, 4) ``x0 y0 x1 y1``: every polygon edge and wall piece (not boxes, not
            the arena), the shapes the LiDAR intersects one segment at a time.
    """

    def __init__(
        self,
        bounds: Sequence[float],
        boxes: npt.ArrayLike = (),
        polygons: Sequence[np.ndarray] = (),
        walls: Sequence[np.ndarray] = (),
        circles: npt.ArrayLike = (),
        grid: OccupancyGrid | None = None,
    ) -> None:
        self.bounds = _readonly(np.asarray(bounds, dtype=np.float64).reshape(4))
        self.boxes = _readonly(np.asarray(boxes, dtype=np.float64).reshape(-1, 4))
        self.polygons = tuple(
            _readonly(np.asarray(p, dtype=np.float64).reshape(-1, 2)) for p in polygons
        )
        self.walls = tuple(_readonly(np.asarray(w, dtype=np.float64).reshape(-1, 2)) for w in walls)
        self.circles = _readonly(np.asarray(circles, dtype=np.float64).reshape(-1, 3))
        self.grid = grid
        pieces = [np.hstack([p, np.roll(p, -1, axis=0)]) for p in self.polygons]
        pieces += [np.hstack([w[:-1], w[1:]]) for w in self.walls]
        self.segments = _readonly(np.vstack(pieces) if pieces else np.zeros((0, 4)))
        # polygon p's edges: segments[polygon_edges[p] : polygon_edges[p + 1]] (then the walls')
        self.polygon_edges = _readonly(np.cumsum([0] + [len(p) for p in self.polygons]))
        f32 = [
            _readonly(a.astype(np.float32))
            for a in (self.bounds, self.boxes, self.segments, self.circles)
        ]
        self._grid = (grid.field, _readonly(grid.params())) if grid else (EMPTY_FIELD, EMPTY_PARAMS)
        self._lidar = (f32[0], f32[1], f32[2], f32[3], *self._grid)

    def all_segments(self) -> np.ndarray:
        """Every static boundary as segments (S', 4): arena walls, box edges, polygons, walls
        (not the circles, not the grid)."""
        xmin, ymin, xmax, ymax = self.bounds
        out = [
            _box_edges(np.array([[xmin, ymin, xmax, ymax]])),
            _box_edges(self.boxes),
            self.segments,
        ]
        return np.vstack(out)

    def clearance(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Distance from points to the nearest static surface (0 inside an obstacle or outside
        the arena); ``x`` and ``y`` broadcast together."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
        px, py = np.ascontiguousarray(x).ravel(), np.ascontiguousarray(y).ravel()
        d = np.empty(len(px))
        _clearances(px, py, *self.arrays(), d)
        return d.reshape(x.shape)

    def lidar_arrays(self) -> tuple[A, A, A, A, A, A]:
        """``bounds, boxes, segments, circles`` in float32 and the grid's ``field, params``:
        what :mod:`sim.lidar` casts against."""
        return self._lidar

    def arrays(self) -> ClearanceArrays:
        """``bounds, boxes, segments, polygon_edges, circles, grid field, grid params``: what
        :func:`point_clearance` reads."""
        return (self.bounds, self.boxes, self.segments, self.polygon_edges, self.circles,
                *self._grid)  # fmt: skip


@njit(cache=True, nogil=True)
def point_clearance(
    x: float,
    y: float,
    bounds: np.ndarray,
    boxes: np.ndarray,
    segments: np.ndarray,
    polygon_edges: np.ndarray,
    circles: np.ndarray,
    grid_field: np.ndarray,
    grid_params: np.ndarray,
) -> float:
    """Distance from ``(x, y)`` to the nearest static surface of :meth:`StaticGeometry.arrays`
    (0 inside a box, circle or polygon, by the even-odd rule, or outside the arena; the grid's
    distance is exact below ``sim.occupancy_grid.NEAR``)."""
    d = min(min(x - bounds[0], bounds[2] - x), min(y - bounds[1], bounds[3] - y))
    if d < 0.0:
        d = 0.0
    for b in range(len(boxes)):
        gx = max(max(boxes[b, 0] - x, x - boxes[b, 2]), 0.0)
        gy = max(max(boxes[b, 1] - y, y - boxes[b, 3]), 0.0)
        d = min(d, np.hypot(gx, gy))
    for s in range(len(segments)):
        x0, y0 = segments[s, 0], segments[s, 1]
        ex, ey = segments[s, 2] - x0, segments[s, 3] - y0
        qx, qy = x - x0, y - y0
        length2 = ex * ex + ey * ey
        u = min(max((qx * ex + qy * ey) / (length2 if length2 > 0 else 1.0), 0.0), 1.0)
        d = min(d, np.hypot(qx - u * ex, qy - u * ey))
    for c in range(len(circles)):
        cx, cy, reach = x - circles[c, 0], y - circles[c, 1], d + circles[c, 2]
        if cx * cx + cy * cy < reach * reach:  # nearer than the nearest so far
            d = max(np.sqrt(cx * cx + cy * cy) - circles[c, 2], 0.0)
    if grid_field.shape[0] and d > 0.0:
        d = min(d, grid_clearance(x, y, grid_field, grid_params))
    for p in range(len(polygon_edges) - 1):
        odd = False
        for s in range(polygon_edges[p], polygon_edges[p + 1]):
            x0, y0, x1, y1 = segments[s, 0], segments[s, 1], segments[s, 2], segments[s, 3]
            if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
                odd = not odd
        if odd:
            return 0.0
    return d


@njit(cache=True, nogil=True)
def _clearances(
    px: np.ndarray,
    py: np.ndarray,
    bounds: np.ndarray,
    boxes: np.ndarray,
    segments: np.ndarray,
    polygon_edges: np.ndarray,
    circles: np.ndarray,
    grid_field: np.ndarray,
    grid_params: np.ndarray,
    out: np.ndarray,
) -> None:
    for i in range(len(px)):
        out[i] = point_clearance(
            px[i], py[i], bounds, boxes, segments, polygon_edges, circles, grid_field, grid_params
        )


def _box_edges(boxes: np.ndarray) -> np.ndarray:
    x0, y0, x1, y1 = (boxes[:, i] for i in range(4))
    edges = [(x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)]
    return np.stack([np.stack(e, axis=1) for e in edges], axis=1).reshape(-1, 4)
