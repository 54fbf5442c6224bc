"""A static occupancy grid as a shape of the world: a map read from a file (a SLAM map), exact.

The obstacle is the union of the occupied cells, each a square of ``resolution`` metres: cell
``(i, j)`` (row ``i`` from the bottom, y up) spans ``x0 + [j, j + 1] res`` by ``y0 + [i, i + 1]
res``. The grid is held once, whatever the number of worlds that see it.

Two compiled kernels read it, both through one byte per cell, ``field``: 0 in an occupied cell,
elsewhere 1 + a lower bound, in whole cells, of the distance from any point of the cell to the
nearest occupied square (the Euclidean distance transform between cell centres less ``sqrt 2``,
rounded down, at most 254). A byte, not a float, because a walk's lookups miss the caches of a
big map: at 0.03 m a building floor's field is 1.5 MB, not 6.

- :func:`grid_ray`: the first occupied square a ray enters (a DDA walk from cell to cell that
  jumps ahead by ``field`` where the way is clear), exact to float rounding;
- :func:`grid_clearance`: the distance from a point to the nearest occupied square, exact below
  :data:`NEAR` (a search in square rings around the point's cell, which stops once no nearer
  square can follow), and a lower bound of at least :data:`NEAR` beyond it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

NEAR = 0.5  # m: grid clearance is exact below this (collisions, starts, paths need less)
SQRT2 = math.sqrt(2.0)


class OccupancyGrid:
    """An (H, W) occupancy grid of ``resolution`` metres, its lower-left corner at ``origin``.

    Attributes:
        occupied: (H, W) bool, row 0 at the bottom (read-only).
        resolution: the cell size (m); origin: ``(x0, y0)`` (m).
        field: (H, W) uint8, 0 in occupied cells, else 1 + the lower bound (whole cells, at
            most 254) of the distance from the cell to the nearest occupied square (the kernels'
            input).
    """

    def __init__(
        self, occupied: np.ndarray, resolution: float, origin: tuple[float, float] = (0.0, 0.0)
    ) -> None:
        from scipy import ndimage  # imported here: it is slow to import and only loading needs it

        occ = np.asarray(occupied, dtype=bool)
        if occ.ndim != 2 or not occ.size:
            raise ValueError(f"an occupancy grid is a non-empty 2-D array (got shape {occ.shape})")
        if not resolution > 0:
            raise ValueError(f"resolution must be positive (got {resolution})")
        self.occupied = occ.copy()
        self.occupied.flags.writeable = False
        self.resolution = float(resolution)
        self.origin = (float(origin[0]), float(origin[1]))
        if occ.any():
            centres = np.asarray(ndimage.distance_transform_edt(~occ))
            bound = np.floor(np.maximum(centres - SQRT2, 0.0))
        else:
            bound = np.full(occ.shape, 254.0)
        self.field = np.where(occ, 0, 1 + np.minimum(bound, 254)).astype(np.uint8)
        self.field.flags.writeable = False

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) cells."""
        h, w = self.occupied.shape
        return h, w

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``x0 y0 x1 y1``: the extent of the grid (m)."""
        (x0, y0), (h, w), res = self.origin, self.shape, self.resolution
        return x0, y0, x0 + w * res, y0 + h * res

    def params(self) -> np.ndarray:
        """``x0, y0, resolution`` as the kernels take them (float64)."""
        return np.array([*self.origin, self.resolution])


EMPTY_FIELD = np.zeros((0, 0), dtype=np.uint8)  # the kernels' input when a world has no grid
EMPTY_PARAMS = np.array([0.0, 0.0, 1.0])


@njit(cache=True, nogil=True)
def grid_ray(
    px: float, py: float, dx: float, dy: float, tmax: float, field: np.ndarray, params: np.ndarray
) -> float:  # pragma: no cover - numba
    """Distance along the ray from ``(px, py)`` along the unit direction ``(dx, dy)`` to the
    first occupied square of the grid (``field``, ``params`` = x0, y0, res), or ``tmax`` if
    none is nearer (0 from inside an occupied square)."""
    h, w = field.shape
    if h == 0:
        return tmax
    res = params[2]
    gx, gy = (px - params[0]) / res, (py - params[1]) / res  # in cells
    limit = tmax / res
    # where the ray is on the grid: the slab method against [0, w] x [0, h]
    t0, t1 = 0.0, limit
    if dx != 0.0:
        a, b = -gx / dx, (w - gx) / dx
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    elif not 0.0 <= gx <= w:
        return tmax
    if dy != 0.0:
        a, b = -gy / dy, (h - gy) / dy
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    elif not 0.0 <= gy <= h:
        return tmax
    if t0 > t1:
        return tmax
    t = t0
    i = min(max(int(math.floor(gy + t * dy)), 0), h - 1)
    j = min(max(int(math.floor(gx + t * dx)), 0), w - 1)
    step_j, step_i = (1 if dx > 0 else -1), (1 if dy > 0 else -1)
    while True:
        f = field[i, j]
        if f == 0:
            return t * res
        if f >= 2:  # nothing occupied within f - 1 cells of this cell: jump
            t += f - 1
            if t >= t1:
                return tmax
            i = min(max(int(math.floor(gy + t * dy)), 0), h - 1)
            j = min(max(int(math.floor(gx + t * dx)), 0), w - 1)
            continue
        # to the next cell boundary the ray crosses
        tx = ((j + (1 if dx > 0 else 0)) - gx) / dx if dx != 0.0 else math.inf
        ty = ((i + (1 if dy > 0 else 0)) - gy) / dy if dy != 0.0 else math.inf
        if tx < ty:
            t, j = max(t, tx), j + step_j
        else:
            t, i = max(t, ty), i + step_i
        if t >= t1 or i < 0 or i >= h or j < 0 or j >= w:
            return tmax


@njit(cache=True, nogil=True)
def grid_clearance(x: float, y: float, field: np.ndarray, params: np.ndarray) -> float:
    """Distance from ``(x, y)`` to the nearest occupied square of the grid (0 inside one), exact
    below :data:`NEAR`; beyond it a lower bound of at least :data:`NEAR` (``inf`` without a
    grid)."""  # pragma: no cover - numba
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
    near = NEAR / res
    f = field[ci, cj] - 1.0  # the lower bound (-1: occupied)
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
