"""Static geometry of a world: the arena walls, axis-aligned boxes, polygons, thin walls, circles
and an occupancy grid.

Everything is in metres (x right, y up). The arena is the rectangle ``bounds`` that the robot
lives inside; obstacles are the shapes the robot must stay out of. The LiDAR (``sim.lidar``)
and the collision test (``StaticGeometry.clearance``) read the same arrays.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from numba import njit

from sim.occupancy_grid import EMPTY_FIELD, EMPTY_PARAMS, NEAR, OccupancyGrid

A = np.ndarray
ClearanceArrays = tuple[A, A, A, A, A, A, A, A, A]
"""``bounds, boxes, segments, polygon_edges, circles, circle index, its cells, grid field, grid
params``."""
INDEXED_CIRCLES = 16  # more circles than this are looked up by cell for the clearance
CIRCLE_CELL = 0.5  # m, the cells of that index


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
        self._circle_index = _circle_index(self.circles)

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

    def clearance(
        self, x: np.ndarray | float, y: np.ndarray | float, cap: float = NEAR
    ) -> np.ndarray:
        """Distance from points to the nearest static surface (0 inside an obstacle or outside
        the arena); ``x`` and ``y`` broadcast together. With a grid or many circles it is exact
        below ``cap`` (at most ``NEAR``) and at least ``cap`` beyond: a test against a distance
        asks for no more (a collision: the robot's radius)."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
        px, py = np.ascontiguousarray(x).ravel(), np.ascontiguousarray(y).ravel()
        d = np.empty(len(px))
        _clearances(px, py, *self.arrays(), min(float(cap), NEAR), d)
        return d.reshape(x.shape)

    def lidar_arrays(self) -> tuple[A, A, A, A, A, A]:
        """``bounds, boxes, segments, circles`` in float32 and the grid's ``field, params``:
        what :mod:`sim.lidar` casts against."""
        return self._lidar

    def arrays(self) -> ClearanceArrays:
        """``bounds, boxes, segments, polygon_edges, circles, circle index, its cells, grid
        field, grid params``: what :func:`point_clearance` reads."""
        return (self.bounds, self.boxes, self.segments, self.polygon_edges, self.circles,
                *self._circle_index, *self._grid)  # fmt: skip


@njit(cache=True, nogil=True)
def point_clearance(
    x: float,
    y: float,
    bounds: np.ndarray,
    boxes: np.ndarray,
    segments: np.ndarray,
    polygon_edges: np.ndarray,
    circles: np.ndarray,
    circle_index: np.ndarray,
    circle_cells: np.ndarray,
    grid_field: np.ndarray,
    grid_params: np.ndarray,
    near: float,
) -> float:
    """Distance from ``(x, y)`` to the nearest static surface of :meth:`StaticGeometry.arrays`
    (0 inside a box, circle or polygon, by the even-odd rule, or outside the arena). Where the
    circles are many (an index) or there is a grid, it is exact below ``near`` (at most
    ``NEAR``) and at least ``near`` beyond."""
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
    if len(circle_index):  # the circles that may lie within NEAR of the point's cell
        x0, y0, cell, nx, ny = circle_cells
        bx = min(max(int((x - x0) / cell), 0), int(nx) - 1)
        by = min(max(int((y - y0) / cell), 0), int(ny) - 1)
        b, offset = by * int(nx) + bx, int(nx * ny) + 1
        d = min(d, near)
        for q in range(circle_index[b], circle_index[b + 1]):
            c = circle_index[offset + q]
            cx, cy, reach = x - circles[c, 0], y - circles[c, 1], d + circles[c, 2]
            if cx * cx + cy * cy < reach * reach:  # nearer than the nearest so far
                d = max(np.sqrt(cx * cx + cy * cy) - circles[c, 2], 0.0)
    else:
        for c in range(len(circles)):
            cx, cy, reach = x - circles[c, 0], y - circles[c, 1], d + circles[c, 2]
            if cx * cx + cy * cy < reach * reach:  # nearer than the nearest so far
                d = max(np.sqrt(cx * cx + cy * cy) - circles[c, 2], 0.0)
    if grid_field.shape[0] and d > 0.0:
        d = min(d, grid_clearance(x, y, grid_field, grid_params, near))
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
def grid_clearance(
    x: float, y: float, field: np.ndarray, params: np.ndarray, cap: float
) -> float:  # pragma: no cover - numba
    """Distance from ``(x, y)`` to the nearest occupied square of the grid (0 inside one), exact
    below ``cap``; beyond it a lower bound of at least ``cap`` (``inf`` without a grid)."""
    h, w = field.shape
    if h == 0:
        return math.inf
    res = params[2]
    gx, gy = (x - params[0]) / res, (y - params[1]) / res
    ci = min(max(int(math.floor(gy)), 0), h - 1)
    cj = min(max(int(math.floor(gx)), 0), w - 1)
    # how far the point lies outside its (clamped) cell: rings are bounded from that cell
    ox = max(max(cj - gx, gx - (cj + 1)), 0.0)
    oy = max(max(ci - gy, gy - (ci + 1)), 0.0)
    outside = math.hypot(ox, oy)
    near = cap / res
    f = 0.5 * (field[ci, cj] - 1.0)  # the lower bound in cells (negative: occupied)
    if f < 0 and outside == 0.0:
        return 0.0
    if f - outside >= near:
        return (f - outside) * res
    best = math.inf
    k = 0
    while True:
        # every cell of ring k is at least k - 1 cells from any point of the centre cell
        if (k - 1) - outside >= min(best, near) or k > h + w:
            break
        for i in range(ci - k, ci + k + 1):
            if i < 0 or i >= h:
                continue
            edge = i == ci - k or i == ci + k
            j = cj - k
            while j <= cj + k:
                if 0 <= j < w and field[i, j] == 0:
                    ex = max(max(j - gx, gx - (j + 1)), 0.0)
                    ey = max(max(i - gy, gy - (i + 1)), 0.0)
                    best = min(best, math.hypot(ex, ey))
                j = j + 1 if edge else j + 2 * k if k > 0 else j + 1
        k += 1
    if best < near:
        return best * res
    return max(near, f - outside) * res


@njit(cache=True, nogil=True)
def _clearances(
    px: np.ndarray,
    py: np.ndarray,
    bounds: np.ndarray,
    boxes: np.ndarray,
    segments: np.ndarray,
    polygon_edges: np.ndarray,
    circles: np.ndarray,
    circle_index: np.ndarray,
    circle_cells: np.ndarray,
    grid_field: np.ndarray,
    grid_params: np.ndarray,
    near: float,
    out: np.ndarray,
) -> None:
    for i in range(len(px)):
        out[i] = point_clearance(px[i], py[i], bounds, boxes, segments, polygon_edges, circles,
                                 circle_index, circle_cells, grid_field, grid_params,
                                 near)  # fmt: skip


def _circle_index(circles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For more than ``INDEXED_CIRCLES`` circles: the circles that may lie within ``NEAR`` of each
    ``CIRCLE_CELL`` cell over their extent (``NEAR`` wider: a point beyond is farther than that
    from all of them), as one int64 array (the B + 1 offsets of the cells' lists, then the
    lists), and the cells' ``x0, y0, cell, nx, ny``; else two empty arrays."""
    if len(circles) <= INDEXED_CIRCLES:
        return _readonly(np.zeros(0, np.int64)), _readonly(np.zeros(5))
    x0, y0 = (circles[:, :2] - circles[:, 2:]).min(axis=0) - NEAR
    x1, y1 = (circles[:, :2] + circles[:, 2:]).max(axis=0) + NEAR
    nx = max(1, int(np.ceil((x1 - x0) / CIRCLE_CELL)))
    ny = max(1, int(np.ceil((y1 - y0) / CIRCLE_CELL)))
    lists: list[list[int]] = [[] for _ in range(nx * ny)]
    for c, (cx, cy, r) in enumerate(circles):
        reach = r + NEAR
        i0, i1 = (np.clip(np.floor((cy + np.array([-reach, reach]) - y0) / CIRCLE_CELL), 0, ny - 1)
                  .astype(int))  # fmt: skip
        j0, j1 = (np.clip(np.floor((cx + np.array([-reach, reach]) - x0) / CIRCLE_CELL), 0, nx - 1)
                  .astype(int))  # fmt: skip
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                lists[i * nx + j].append(c)
    offsets = np.cumsum([0] + [len(items) for items in lists])
    flat = np.array([c for items in lists for c in items], dtype=np.int64)
    cells = np.array([x0, y0, CIRCLE_CELL, nx, ny], dtype=np.float64)
    return _readonly(np.concatenate([offsets, flat]).astype(np.int64)), _readonly(cells)


def _box_edges(boxes: np.ndarray) -> np.ndarray:
    x0, y0, x1, y1 = (boxes[:, i] for i in range(4))
    edges = [(x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)]
    return np.stack([np.stack(e, axis=1) for e in edges], axis=1).reshape(-1, 4)
