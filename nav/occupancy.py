"""Occupancy grids built from the robot's own scans and odometry, one per world (no prior map).

Each cell keeps a small evidence score: a beam's return adds ``HIT`` to the cell it ends in, a
beam passing through a cell (up to ``clear_range``) takes ``MISS`` off, within [0, ``MAX_SCORE``];
a cell is occupied while its score is positive. A wall hit again and again stays, a grazing beam
does not erase it, and a moving obstacle's trail clears once the robot has seen through it a
few times. Unknown space is free. Cells are those of :class:`nav.planner.GridGraph`.
A scan changes each cell once at most: the cells its beams pass are cleared, then the cells its
returns fall in are marked (the scan update is compiled with numba: the navigator makes one per
world and step).

Returns flagged as moving (:mod:`nav.moving`) add no evidence: the cell they fall in is occupied
for that scan alone (``transient``) and becomes ``dynamic``, its evidence dropped; any later
return in a dynamic cell counts as moving too (a walker is not seen moving in every scan). So a
moving obstacle is mapped where it is and leaves no trail. A cell whose evidence is full (seen
occupied scan after scan: structure) does not become dynamic; a flag there is more likely an
odometry error than a walker (a real robot's scans while it turns).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from nav.planner import GridGraph

HIT, MISS, MAX_SCORE = 2, 1, 6


class OccupancyMap:
    """``score`` (N, H * W) uint8 evidence per cell in each of N worlds, ``transient`` (N, H * W)
    the cells of the last scan's moving returns, ``dynamic`` the cells moving returns have
    fallen in; :attr:`occupied`."""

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
        self.transient = np.zeros((num_worlds, graph.size), dtype=bool)
        self.dynamic = np.zeros((num_worlds, graph.size), dtype=bool)
        steps = int(np.ceil(min(clear_range, range_max) / graph.cell))
        self._ray = (np.arange(steps) + 0.5) * graph.cell  # sample distances along a beam

    @property
    def occupied(self) -> np.ndarray:
        """(N, H * W) bool: the cells seen occupied (by the last scan's moving returns too)."""
        return self.occupied_in(slice(None))

    def occupied_in(self, idx: np.ndarray | slice) -> np.ndarray:
        """(k, H * W) bool: :attr:`occupied` of worlds ``idx`` alone."""
        return (self.score[idx] > 0) | self.transient[idx]

    LAYERS = ("score", "transient", "dynamic")

    def clear(self, idx: np.ndarray) -> None:
        """Forget the maps of worlds ``idx`` (a new episode)."""
        for layer in self.LAYERS:
            getattr(self, layer)[idx] = 0

    def keep(self, rows: np.ndarray) -> None:
        """Go on with worlds ``rows`` alone."""
        for layer in self.LAYERS:
            setattr(self, layer, getattr(self, layer)[rows])

    def update(
        self,
        idx: np.ndarray,
        pose: np.ndarray,
        ranges: np.ndarray,
        moving: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Add one scan ``ranges`` (k, B: one per beam angle, any count and field of view;
        ``inf`` for no return) taken at ``pose`` (k, 3) to worlds ``idx`` (k,); ``moving``
        (k, B) flags the returns of moving obstacles (default: none).

        Returns the cells that became occupied (were not at the scan before): their worlds'
        positions in ``idx`` and flat cells.
        """
        g, (h, w) = self.graph, self.graph.shape
        idx = np.asarray(idx, dtype=np.int64)
        angle = pose[:, 2:3] + self.beams
        r = np.ascontiguousarray(ranges, dtype=np.float64)
        pos = np.empty(r.size, dtype=np.int64)
        cells = np.empty(r.size, dtype=np.int64)
        moving = np.zeros(r.shape, bool) if moving is None else np.ascontiguousarray(moving)
        count = _scan_update(
            self.score, self.transient, self.dynamic, moving, idx,
            np.ascontiguousarray(pose[:, 0]), np.ascontiguousarray(pose[:, 1]), np.cos(angle),
            np.sin(angle), r, self._ray, self.range_max, g.cell, g.origin[0], g.origin[1], h, w,
            pos, cells,
        )  # fmt: skip
        return pos[:count], cells[:count]


@njit(cache=True, nogil=True, inline="always")
def _cell(dx: float, dy: float, cell: float, height: int, width: int) -> int:
    """The flat cell at (``dx``, ``dy``) from the grid's corner, -1 off the grid (cells as
    GridGraph.cells clips them)."""
    if not (0.0 <= dx < width * cell and 0.0 <= dy < height * cell):
        return -1
    i = min(max(int(np.floor(dy / cell)), 0), height - 1)
    return i * width + min(max(int(np.floor(dx / cell)), 0), width - 1)


@njit(cache=True, nogil=True, inline="always")
def _touch(v: int, seen: np.ndarray, touched: np.ndarray, n: int) -> int:
    """Add cell ``v`` (-1: none), if not ``seen`` in this scan yet, as ``touched[n]``; the new
    count."""
    if v < 0 or seen[v]:
        return n
    seen[v] = True
    touched[n] = v
    return n + 1


@njit(cache=True, nogil=True)
def _scan_update(
    score: np.ndarray,
    transient: np.ndarray,
    dynamic: np.ndarray,
    moving: np.ndarray,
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
    cell short) or of its range, then mark the cells of the returns: ``transient`` (and
    ``dynamic`` unless their ``score`` is full, their score dropped) for the ``moving`` ones and
    those in dynamic cells, ``score`` for the others. Writes the cells that became occupied into
    ``new_pos`` (position in ``idx``) and ``new_cells``; returns their count."""
    k, beams = ranges.shape
    seen = np.zeros(height * width, dtype=np.bool_)
    was = np.zeros(height * width, dtype=np.bool_)  # a cell of the last scan's moving returns
    touched = np.empty(beams * max(len(ray), 1), dtype=np.int64)
    count = 0
    for g in range(k):
        row, now, dyn = score[idx[g]], transient[idx[g]], dynamic[idx[g]]
        was[:] = now
        now[:] = False
        n = 0
        for b in range(beams):
            r = ranges[g, b]
            reach = r - cell if r < range_max else r
            for t in ray:
                if not t < reach:
                    break
                fx, fy = x[g] + t * cos[g, b], y[g] + t * sin[g, b]
                n = _touch(_cell(fx - x0, fy - y0, cell, height, width), seen, touched, n)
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
            v = _cell(hx - x0, hy - y0, cell, height, width)
            if moving[g, b] and v >= 0 and row[v] < MAX_SCORE:
                dyn[v] = True
            n = _touch(v, seen, touched, n)
        for q in range(n):
            v = touched[q]
            seen[v] = False
            if dyn[v]:
                before = row[v] > 0 or was[v]
                row[v] = 0
                if not before:
                    new_pos[count] = g
                    new_cells[count] = v
                    count += 1
                now[v] = True
                continue
            if row[v] == 0 and not was[v]:
                new_pos[count] = g
                new_cells[count] = v
                count += 1
            row[v] = min(row[v], MAX_SCORE - HIT) + HIT
    return count
