"""Shortest paths on grids: the neighbour moves of an (H, W) grid, searched for k cost grids of
that shape at once (:func:`nav.search.search_grids`).

Cells are indexed row-major, row = y: cell ``(i, j)`` has its centre at
``(x0 + (j + 0.5) cell, y0 + (i + 0.5) cell)``, the grid's ``origin`` ``(x0, y0)`` being
``(0, 0)`` in the simulator's arenas and anywhere in a robot's odometry frame. A cell's
*cost* (k, H * W) multiplies the length of the edges at it (an edge costs its length times the
mean of its two cells' costs); ``inf`` keeps a path out (scipy's
Dijkstra never improves a distance through an infinite edge).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from nav.search import near_distance, search_grids, trace_paths

KING = ((0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1))
KNIGHT = ((1, 2), (2, 1), (2, -1), (1, -2), (-1, -2), (-2, -1), (-2, 1), (-1, 2))


class GridGraph:
    """The neighbour moves of an (H, W) grid of ``cell``-metre cells: 8 neighbours, or 16 with
    the knight moves (paths within 2.7 % of the Euclidean length instead of 8.2 %); its lower
    left corner lies at ``origin`` (m)."""

    def __init__(
        self,
        shape: tuple[int, int],
        cell: float,
        neighbours: int = 8,
        origin: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        if neighbours not in (8, 16):
            raise ValueError(f"neighbours must be 8 or 16 (got {neighbours})")
        self.shape, self.cell = (int(shape[0]), int(shape[1])), float(cell)
        self.origin = (float(origin[0]), float(origin[1]))
        moves = np.array(KING + (KNIGHT if neighbours == 16 else ()), dtype=np.int64)
        self.di, self.dj = moves[:, 0].copy(), moves[:, 1].copy()
        self.length = cell * np.hypot(self.di, self.dj)

    @property
    def size(self) -> int:
        """Cells of one grid."""
        return self.shape[0] * self.shape[1]

    def cells(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Flat index of the cell holding each point (points outside go to the nearest cell)."""
        (h, w), (x0, y0) = self.shape, self.origin
        i = np.clip(np.floor((np.asarray(y) - y0) / self.cell).astype(np.intp), 0, h - 1)
        j = np.clip(np.floor((np.asarray(x) - x0) / self.cell).astype(np.intp), 0, w - 1)
        return i * w + j

    def inside(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Whether each point lies on the grid."""
        (h, w), (x0, y0) = self.shape, self.origin
        return (x >= x0) & (y >= y0) & (x < x0 + w * self.cell) & (y < y0 + h * self.cell)

    def centres(self, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x, y of the centres of flat cell indices."""
        i, j = np.divmod(cells, self.shape[1])
        return self.origin[0] + (j + 0.5) * self.cell, self.origin[1] + (i + 0.5) * self.cell

    def search(
        self,
        cost: np.ndarray,
        goals: np.ndarray,
        targets: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Cost to go (k, H * W) from every cell to the goal cell of each of k grids, and the
        next cell toward the goal (k, H * W; -1 at the goal and where none is reachable).
        With ``targets`` (k,) cells, each search stops once its target's cost is known (A*):
        the costs of the target and of the cells on its path are exact, the others are not."""
        cost = np.ascontiguousarray(np.atleast_2d(cost), dtype=np.float64)
        k = len(cost)
        dist = np.empty(cost.shape)
        nxt = np.empty(cost.shape, dtype=np.int64)
        search_grids(
            cost,
            self.shape[1],
            self.di,
            self.dj,
            self.length,
            np.reshape(goals, -1).astype(np.int64),
            np.full(k, -1, np.int64)
            if targets is None
            else np.reshape(targets, -1).astype(np.int64),
            self.cell,
            dist,
            nxt,
        )
        return dist, nxt

    def trace(self, nxt: np.ndarray, start: np.ndarray, max_cells: int) -> np.ndarray:
        """Cells (k, max_cells) of the paths from ``start`` (k,) along ``nxt`` (k, H * W); a path
        that ends early repeats its last cell."""
        path = np.empty((len(start), max_cells), dtype=np.int64)
        trace_paths(np.asarray(nxt, dtype=np.int64), np.asarray(start, dtype=np.int64), path)
        return path

    def near_distance(self, occupied: np.ndarray, reach: float) -> np.ndarray:
        """Distance (k, H * W, m) from each cell's centre to the nearest occupied cell's centre
        of its grid (``occupied`` (k, H * W) bool), where that is below ``reach``; ``inf``
        elsewhere."""
        r = int(np.ceil(reach / self.cell))
        di, dj = np.mgrid[-r : r + 1, -r : r + 1].reshape(2, -1)
        gap = self.cell * np.hypot(di, dj)
        keep = gap < reach
        out = np.full(occupied.shape, np.inf)
        near_distance(
            np.ascontiguousarray(occupied), self.shape[1], di[keep], dj[keep], gap[keep], out
        )
        return out


def free_space_cost(
    scenario: Any, radius: float, cell: float, goal: np.ndarray | None = None
) -> tuple[GridGraph, np.ndarray]:
    """The true map of a scenario's static obstacles as a cost grid over its arena: 1 where a
    disc of ``radius`` centred in the cell is clear, ``inf`` elsewhere; the cell of ``goal``
    (default: the scenario's first) is always free."""
    x0, y0, x1, y1 = scenario.bounds
    h, w = int(np.ceil((y1 - y0) / cell)), int(np.ceil((x1 - x0) / cell))
    graph = GridGraph((h, w), cell, neighbours=16, origin=(x0, y0))
    x, y = graph.centres(np.arange(graph.size))
    cost = np.where(scenario.geometry.clearance(x, y) >= radius, 1.0, np.inf)
    goal = scenario.goal if goal is None else goal
    cost[graph.cells(goal[0], goal[1])] = 1.0
    return graph, cost


def shortest_path_length(
    scenario: Any,
    radius: float,
    x: np.ndarray,
    y: np.ndarray,
    goal_radius: float,
    cell: float,
    goals: np.ndarray | None = None,
) -> np.ndarray:
    """The shortest path (m) a disc of ``radius`` drives from each ``(x, y)`` until it is within
    ``goal_radius`` of its goal (``goals`` (n, 2); default the scenario's first), through the
    static obstacles (16-neighbour grid of ``cell`` metres: the geodesic distance to the goal
    less the goal radius; ``inf`` if none). One search per distinct goal."""
    x, y = np.broadcast_arrays(np.asarray(x, np.float64), np.asarray(y, np.float64))
    shape, x, y = x.shape, x.ravel(), y.ravel()
    if goals is None:
        goals = np.broadcast_to(scenario.goal, (len(x), 2))
    out = np.empty(len(x))
    distinct, which = np.unique(np.asarray(goals, np.float64), axis=0, return_inverse=True)
    for k, goal in enumerate(distinct):
        graph, cost = free_space_cost(scenario, radius, cell, goal)
        dist, _ = graph.search(cost[None], graph.cells(goal[0], goal[1])[None])
        rows = np.flatnonzero(which.reshape(-1) == k)
        out[rows] = np.maximum(dist[0, graph.cells(x[rows], y[rows])] - goal_radius, 0.0)
    return out.reshape(shape)
