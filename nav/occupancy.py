"""Occupancy grids built from the robot's own scans and odometry, one per world (no prior map).

A beam's return marks the cell it ends in occupied; the cells a beam passes through (up to
``clear_range``) are marked free, so that a moving obstacle's trail clears once the robot sees
through it. Unknown space is free. Cells are those of :class:`nav.planner.GridGraph`.
"""

from __future__ import annotations

import numpy as np

from nav.planner import GridGraph


class OccupancyMap:
    """``occupied`` (N, H * W) bool: the cells seen occupied in each of N worlds."""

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
        self.occupied = np.zeros((num_worlds, graph.size), dtype=bool)
        steps = int(np.ceil(min(clear_range, range_max) / graph.cell))
        self._ray = (np.arange(steps) + 0.5) * graph.cell  # sample distances along a beam

    def clear(self, idx: np.ndarray) -> None:
        """Forget the maps of worlds ``idx`` (a new episode)."""
        self.occupied[idx] = False

    def update(
        self, idx: np.ndarray, pose: np.ndarray, ranges: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Add one scan ``ranges`` (k, B) taken at ``pose`` (k, 3) to worlds ``idx`` (k,).

        Returns the cells that became occupied: their worlds' positions in ``idx`` and flat cells.
        """
        g, (h, w) = self.graph, self.graph.shape
        x, y = pose[:, 0:1], pose[:, 1:2]
        angle = pose[:, 2:3] + self.beams
        c, s = np.cos(angle), np.sin(angle)
        r = np.asarray(ranges, dtype=np.float64)
        hit = r < self.range_max
        rows = np.broadcast_to(np.asarray(idx)[:, None], r.shape)
        if len(self._ray):  # free along each beam, up to one cell short of its return
            reach = np.where(hit, r - g.cell, r)[..., None]
            t = self._ray
            fx, fy = x[..., None] + t * c[..., None], y[..., None] + t * s[..., None]
            ok = (t < reach) & (fx >= 0) & (fy >= 0) & (fx < w * g.cell) & (fy < h * g.cell)
            cells = g.cells(fx[ok], fy[ok])
            self.occupied[np.broadcast_to(rows[..., None], ok.shape)[ok], cells] = False
        hx, hy = x + r * c, y + r * s
        hit &= (hx >= 0) & (hy >= 0) & (hx < w * g.cell) & (hy < h * g.cell)
        world, cells = rows[hit], g.cells(hx[hit], hy[hit])
        new = ~self.occupied[world, cells]
        self.occupied[world, cells] = True
        pos = np.broadcast_to(np.arange(len(idx))[:, None], r.shape)[hit]
        return pos[new], cells[new]
