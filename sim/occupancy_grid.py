"""A static occupancy grid as a shape of the world: a map read from a file (a SLAM map), exact.

The obstacle is the union of the occupied cells, each a square of ``resolution`` metres: cell
``(i, j)`` (row ``i`` from the bottom, y up) spans ``x0 + [j, j + 1] res`` by ``y0 + [i, i + 1]
res``. The grid is held once, whatever the number of worlds that see it.

Two compiled kernels read it (``sim.lidar``'s walk of rays, ``sim.geometry``'s clearance; they
live with their callers, as numba's cache of a function knows nothing of other files), both
through one byte per cell, ``field``: 0 in an occupied cell,
elsewhere 1 + a lower bound, in half cells, of the distance from any point of the cell to the
nearest occupied square (rounded down, at most 253: 126.5 cells). Near obstacles the bound is
the exact distance between the two squares; farther, the Euclidean distance transform between
cell centres less ``sqrt 2``. A byte, not a float: a big map's field is 1.5 MB, not 6, at
0.03 m for a building floor; half cells and exact squares take a walk fewer steps (x1.3 on the
building of bench/bench_worlds.py).

- the first occupied square each ray enters (a DDA walk from cell to cell that jumps ahead by
  ``field`` where the way is clear), exact to float rounding;
- the distance from a point to the nearest occupied square, exact below :data:`NEAR` (a search
  in square rings around the point's cell, which stops once no nearer square can follow), and a
  lower bound of at least :data:`NEAR` beyond it.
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
        field: (H, W) uint8, 0 in occupied cells, else 1 + the lower bound (half cells, at
            most 253) of the distance from the cell to the nearest occupied square (the kernels'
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
            bound = _square_bounds(occ, np.maximum(centres - SQRT2, 0.0), EXACT_CELLS)
        else:
            bound = np.full(occ.shape, np.inf)
        self.field = np.where(occ, 0, 1 + np.minimum(np.floor(2 * bound), 253)).astype(np.uint8)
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
EXACT_CELLS = 8  # cells: below about this, the field holds the exact square-to-square distance


@njit(cache=True, nogil=True)
def _square_bounds(occupied: np.ndarray, centres: np.ndarray, k: int) -> np.ndarray:
    """Per cell, the least distance (cells) from any point of it to an occupied square: exact
    (the distance between the two squares) where the centre-based bound ``centres`` is below
    ``k - 2``, that bound elsewhere (an occupied square then lies beyond ``k - 2`` cells, and
    any outside the window searched is at least ``k`` away)."""  # pragma: no cover - numba
    h, w = occupied.shape
    out = centres.copy()
    for i in range(h):
        for j in range(w):
            if occupied[i, j] or centres[i, j] >= k - 2:
                continue
            best = math.inf
            for a in range(max(0, i - k), min(h, i + k + 1)):
                for b in range(max(0, j - k), min(w, j + k + 1)):
                    if occupied[a, b]:
                        di, dj = max(abs(a - i) - 1, 0), max(abs(b - j) - 1, 0)
                        best = min(best, math.sqrt(di * di + dj * dj))
            out[i, j] = best
    return out
EMPTY_PARAMS = np.array([0.0, 0.0, 1.0])
