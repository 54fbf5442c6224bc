"""Occupancy grids built from the robot's own scans and odometry, one per world (no prior map).

Each cell keeps a small evidence score: a beam's return adds ``HIT`` to the cell it ends in, a
beam passing through a cell (up to ``clear_range``) takes ``MISS`` off, within [0, ``MAX_SCORE``];
a cell is occupied while its score is positive. A wall hit again and again stays, a grazing beam
does not erase it, and a moving obstacle's trail clears once the robot has seen through it a
few times. Unknown space is free. Cells are those of :class:`nav.planner.GridGraph`.
A scan changes each cell once at most: the cells its beams pass are cleared, then the cells its
returns fall in are marked (the scan update is compiled with numba: the navigator makes one per
world and step).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from nav.planner import GridGraph

HIT, MISS, MAX_SCORE = 2, 1, 6


class OccupancyMap:
    """``score`` (N, H * W) uint8 evidence per cell in each of N worlds; :attr:`occupied`."""

    def __init__(
        self,
        num_worlds: int,
        graph: GridGraph,
        beam_angles: np.ndarray,
        range_max: float,
        clear_range: float,
    ) -> None:
        self.graph = graph
        self.beams = np.asarray(beam_angles, dtype=np.float64)
        self.range_max = float(range_max)
        self.score = np.zeros((num_worlds, graph.size), dtype=np.uint8)
        steps = int(np.ceil(min(clear_range, range_max) / graph.cell))
        self._ray = (np.arange(steps) + 0.5) * graph.cell  # sample distances along a beam

    @property
    def occupied(self) -> np.ndarray:
        """(N, H * W) bool: the cells seen occupied."""
        return self.score > 0

    def clear(self, idx: np.ndarray) -> None:
        """Forget the maps of worlds ``idx`` (a new episode)."""
        self.score[idx] = 0

    def update(
        self, idx: np.ndarray, pose: np.ndarray, ranges: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Add one scan ``ranges`` (k, B: one per beam angle, any count and field of view;
        ``inf`` for no return) taken at ``pose`` (k, 3) to worlds ``idx`` (k,).

        Returns the cells that became occupied: their worlds' positions in ``idx`` and flat cells.
        """
        g, (h, w) = self.graph, self.graph.shape
        idx = np.asarray(idx, dtype=np.int64)
        angle = pose[:, 2:3] + self.beams
        r = np.ascontiguousarray(ranges, dtype=np.float64)
        pos = np.empty(r.size, dtype=np.int64)
        cells = np.empty(r.size, dtype=np.int64)
        count = _scan_update(
            self.score, idx, np.ascontiguousarray(pose[:, 0]), np.ascontiguousarray(pose[:, 1]),
            np.cos(angle), np.sin(angle), r, self._ray, self.range_max, g.cell, g.origin[0],
            g.origin[1], h, w, pos, cells,
        )  # fmt: skip
        return pos[:count], cells[:count]


@njit(cache=True, nogil=True)
def _touch(
    dx: float,
    dy: float,
    cell: float,
    height: int,
    width: int,
    seen: np.ndarray,
    touched: np.ndarray,
    n: int,
) -> int:
    """Add the cell at (``dx``, ``dy``) from the grid's corner, if on the grid and not ``seen``
    in this scan yet, as ``touched[n]``; the new count. Cells as GridGraph.cells clips them."""
    if not (0.0 <= dx < width * cell and 0.0 <= dy < height * cell):
        return n
    i = min(max(int(np.floor(dy / cell)), 0), height - 1)
    v = i * width + min(max(int(np.floor(dx / cell)), 0), width - 1)
    if seen[v]:
        return n
    seen[v] = True
    touched[n] = v
    return n + 1


@njit(cache=True, nogil=True)
def _scan_update(
    score: np.ndarray,
    idx: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    cos: np.ndarray,
    sin: np.ndarray,
    ranges: np.ndarray,
    ray: np.ndarray,
    range_max: float,
    cell: float,
    x0: float,
    y0: float,
    height: int,
    width: int,
    new_pos: np.ndarray,
    new_cells: np.ndarray,
) -> int:
    """One scan per world ``idx[g]`` from (``x[g]``, ``y[g]``) along beams (``cos``, ``sin``)
    (k, B) with ``ranges``: clear the cells at the ``ray`` distances short of each return (one
    cell short) or of its range, then mark the cells of the returns. Writes the cells that became
    occupied into ``new_pos`` (position in ``idx``) and ``new_cells``; returns their count."""
    k, beams = ranges.shape
    seen = np.zeros(height * width, dtype=np.bool_)
    touched = np.empty(beams * max(len(ray), 1), dtype=np.int64)
    count = 0
    for g in range(k):
        row = score[idx[g]]
        n = 0
        for b in range(beams):
            r = ranges[g, b]
            reach = r - cell if r < range_max else r
            for t in ray:
                if not t < reach:
                    break
                fx, fy = x[g] + t * cos[g, b], y[g] + t * sin[g, b]
                n = _touch(fx - x0, fy - y0, cell, height, width, seen, touched, n)
        for q in range(n):
            v = touched[q]
            seen[v] = False
            row[v] = max(row[v], MISS) - MISS
        n = 0
        for b in range(beams):
            r = ranges[g, b]
            if not r < range_max:
                continue
            hx, hy = x[g] + r * cos[g, b], y[g] + r * sin[g, b]
            n = _touch(hx - x0, hy - y0, cell, height, width, seen, touched, n)
        for q in range(n):
            v = touched[q]
            seen[v] = False
            if row[v] == 0:
                new_pos[count] = g
                new_cells[count] = v
                count += 1
            row[v] = min(row[v], MAX_SCORE - HIT) + HIT
    return count
