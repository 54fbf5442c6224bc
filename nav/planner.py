"""Shortest paths on grids: the neighbour graph of an (H, W) grid, searched with scipy's
Dijkstra for k cost grids of that shape.

Cells are indexed row-major, row = y: cell ``(i, j)`` has its centre at
``((j + 0.5) cell, (i + 0.5) cell)``. A cell's *cost* (k, H * W) multiplies the length of the
edges at it (an edge costs its length times the mean of its two cells' costs); ``inf`` keeps a
path out (scipy's Dijkstra never improves a distance through an infinite edge).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

KING = ((0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1))
KNIGHT = ((1, 2), (2, 1), (2, -1), (1, -2), (-1, -2), (-2, -1), (-2, 1), (-1, 2))


class GridGraph:
    """The directed neighbour graph of an (H, W) grid of ``cell``-metre cells: 8 neighbours, or
    16 with the knight moves (paths within 2.7 % of the Euclidean length instead of 8.2 %)."""

    def __init__(self, shape: tuple[int, int], cell: float, neighbours: int = 8) -> None:
        if neighbours not in (8, 16):
            raise ValueError(f"neighbours must be 8 or 16 (got {neighbours})")
        self.shape, self.cell = (int(shape[0]), int(shape[1])), float(cell)
        h, w = self.shape
        idx = np.arange(h * w).reshape(h, w)
        srcs, dsts, lengths = [], [], []
        for di, dj in KING + (KNIGHT if neighbours == 16 else ()):
            i, j = np.meshgrid(
                np.arange(max(0, -di), h - max(0, di)),
                np.arange(max(0, -dj), w - max(0, dj)),
                indexing="ij",
            )
            srcs.append(idx[i, j].ravel())
            dsts.append(idx[i + di, j + dj].ravel())
            lengths.append(np.full(i.size, cell * np.hypot(di, dj)))
        src, dst, length = (np.concatenate(a) for a in (srcs, dsts, lengths))
        order = np.argsort(src, kind="stable")  # CSR order: edges grouped by their source
        self.src, self.dst, self.length = src[order], dst[order], length[order]
        self.indptr = np.searchsorted(self.src, np.arange(h * w + 1))
        # int32 indices, as scipy's graph routines take them (no conversion per search)
        n = h * w
        self._graph = csr_matrix(
            (self.length.copy(), self.dst.astype(np.int32), self.indptr.astype(np.int32)),
            shape=(n, n),
        )

    @property
    def size(self) -> int:
        """Cells of one grid."""
        return self.shape[0] * self.shape[1]

    def cells(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Flat index of the cell holding each point (points outside go to the nearest cell)."""
        h, w = self.shape
        i = np.clip(np.floor(np.asarray(y) / self.cell).astype(np.intp), 0, h - 1)
        j = np.clip(np.floor(np.asarray(x) / self.cell).astype(np.intp), 0, w - 1)
        return i * w + j

    def centres(self, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x, y of the centres of flat cell indices."""
        i, j = np.divmod(cells, self.shape[1])
        return (j + 0.5) * self.cell, (i + 0.5) * self.cell

    def search(
        self, cost: np.ndarray, goals: np.ndarray, limit: np.ndarray | float = np.inf
    ) -> tuple[np.ndarray, np.ndarray]:
        """Cost to go (k, H * W) from every cell to the goal cell of each of k grids, and the
        next cell toward the goal (k, H * W; -1 at the goal and where none is reachable).
        Cells farther than ``limit`` (per grid) from the goal are left unsearched (``inf``).

        One scipy Dijkstra per grid on a graph whose structure is built once: on the
        navigator's grids that is several times faster than one block-diagonal graph of all k
        (bench/bench_nav.py --planner-only)."""
        cost = np.atleast_2d(cost)
        weight = self.length * 0.5 * (cost[:, self.src] + cost[:, self.dst])
        dist = np.empty(cost.shape)
        nxt = np.empty(cost.shape, dtype=np.intp)
        limit = np.broadcast_to(limit, len(cost))
        for i, goal in enumerate(np.reshape(goals, -1)):
            self._graph.data = weight[i]
            # the graph is symmetric: distances from the goal are the costs to go to it, and a
            # cell's predecessor on the path from the goal is its next cell toward it
            dist[i], nxt[i] = dijkstra(  # type: ignore[call-overload]  # scipy-stubs: indices takes no int (scipy: array_like or int)
                self._graph, indices=int(goal), return_predecessors=True, limit=limit[i]
            )
        nxt[nxt < 0] = -1
        return dist, nxt

    def trace(self, nxt: np.ndarray, start: np.ndarray, max_cells: int) -> np.ndarray:
        """Cells (k, max_cells) of the paths from ``start`` (k,) along ``nxt`` (k, H * W); a path
        that ends early repeats its last cell."""
        rows = np.arange(len(start))
        path = np.empty((len(start), max_cells), dtype=np.intp)
        cur = np.asarray(start, dtype=np.intp).copy()
        for t in range(max_cells):
            path[:, t] = cur
            step = nxt[rows, cur]
            cur = np.where(step >= 0, step, cur)
        return path


def free_space_cost(scenario: Any, radius: float, cell: float) -> tuple[GridGraph, np.ndarray]:
    """The true map of a scenario's static obstacles as a cost grid: 1 where a disc of ``radius``
    centred in the cell is clear, ``inf`` elsewhere; the goal's cell is always free."""
    h, w = int(np.ceil(scenario.height / cell)), int(np.ceil(scenario.width / cell))
    graph = GridGraph((h, w), cell, neighbours=16)
    x, y = graph.centres(np.arange(graph.size))
    cost = np.where(scenario.geometry.clearance(x, y) >= radius, 1.0, np.inf)
    cost[graph.cells(scenario.goal[0], scenario.goal[1])] = 1.0
    return graph, cost


def shortest_path_length(
    scenario: Any, radius: float, x: np.ndarray, y: np.ndarray, goal_radius: float, cell: float
) -> np.ndarray:
    """The shortest path (m) a disc of ``radius`` drives from each ``(x, y)`` until it is within
    ``goal_radius`` of the scenario's goal, through its static obstacles (16-neighbour grid of
    ``cell`` metres: the geodesic distance to the goal less the goal radius; ``inf`` if none)."""
    graph, cost = free_space_cost(scenario, radius, cell)
    dist, _ = graph.search(cost[None], graph.cells(scenario.goal[0], scenario.goal[1])[None])
    return np.maximum(dist[0, graph.cells(x, y)] - goal_radius, 0.0)
