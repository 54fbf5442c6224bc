"""Occupancy grids built from the robot's own scans and odometry, one per world (no prior map).

Each cell keeps a small evidence score: a beam's return adds ``HIT`` to the cell it ends in, a
beam passing through a cell (up to ``clear_range``) takes ``MISS`` off, within [0, ``MAX_SCORE``];
a cell is occupied while its score is positive. A wall hit again and again stays, a grazing beam
does not erase it, and a moving obstacle's trail clears once the robot has seen through it a
few times. Unknown space is free. Cells are those of :class:`nav.planner.GridGraph`.
"""

from __future__ import annotations

import numpy as np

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
        g = self.graph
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
            ok = (t < reach) & g.inside(fx, fy)
            at = np.broadcast_to(rows[..., None], ok.shape)[ok], g.cells(fx[ok], fy[ok])
            self.score[at] = np.maximum(self.score[at], MISS) - MISS
        hx, hy = x + r * c, y + r * s
        hit &= g.inside(hx, hy)
        world, cells = rows[hit], g.cells(hx[hit], hy[hit])
        before = self.score[world, cells]
        self.score[world, cells] = np.minimum(before, MAX_SCORE - HIT) + HIT
        new = before == 0
        pos = np.broadcast_to(np.arange(len(idx))[:, None], r.shape)[hit]
        return pos[new], cells[new]
