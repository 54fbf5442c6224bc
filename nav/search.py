"""Best-first search on grids, compiled with numba: Dijkstra from a goal cell over k cost grids
at once, or A* toward a target cell that stops when the target is settled.

scipy's ``csgraph.dijkstra`` needs an edge-weight array per grid and searches the whole graph:
about 1-2 ms per 50 x 30 grid, where the navigator's budget is a few tens of microseconds per
replan (bench/bench_planner.py). This searches the cells directly, with the edge weight of
:mod:`nav.planner` (length x mean of the two cells' costs) and a binary heap with decrease-key.
"""

from __future__ import annotations

import numpy as np
from numba import njit

OCTILE = np.sqrt(2.0) - 1.0  # a diagonal step is this much longer than a straight one
UNSEEN, CLOSED = -1, -2  # heap slots of cells not yet reached, and of settled cells


@njit(cache=True, nogil=True)
def search_grids(
    cost: np.ndarray,
    width: int,
    di: np.ndarray,
    dj: np.ndarray,
    length: np.ndarray,
    goals: np.ndarray,
    targets: np.ndarray,
    cell: float,
    dist: np.ndarray,
    nxt: np.ndarray,
) -> None:
    """Fill ``dist`` (k, n) with the cost to go to ``goals[g]`` on grid ``cost[g]`` (n cells,
    rows of ``width``) and ``nxt`` with each cell's next cell toward the goal (-1: none).

    Moves are the offsets (``di``, ``dj``) of lengths ``length``; a move costs its length times
    the mean of its cells' costs (an ``inf`` cell is never entered). Where ``targets[g] >= 0``
    the search is an A* toward that cell (octile distance, or Euclidean with more than 8 moves,
    times the grid's least cost) and stops once the target is settled: the target's cost and
    the cells of the path from it are exact, other cells an upper bound or ``inf``. The open
    cells are a binary heap with decrease-key (each cell in it once), which in the navigator's
    mazes, where a search settles nearly every cell, halves the time of a heap with lazy
    deletion (bench/bench_planner.py).
    """
    k, n = cost.shape
    height = n // width
    king = len(di) == 8  # the 8 neighbours only: the octile distance is a lower bound
    heap = np.empty(n, dtype=np.int64)
    key = np.empty(n)
    pos = np.empty(n, dtype=np.int64)  # a cell's heap slot; UNSEEN, or CLOSED once settled
    for g in range(k):
        c, d, p = cost[g], dist[g], nxt[g]
        d[:] = np.inf
        p[:] = -1
        pos[:] = UNSEEN
        target = targets[g]
        scale = 0.0
        if target >= 0:
            scale = np.inf
            for v in range(n):
                scale = min(scale, c[v])
            scale = cell * max(scale, 0.0) if np.isfinite(scale) else 0.0
        ti, tj = (target // width, target % width) if target >= 0 else (0, 0)
        goal = goals[g]
        d[goal], key[goal] = 0.0, 0.0
        heap[0], pos[goal], size = goal, 0, 1
        while size:
            u = heap[0]  # settle the top cell; the last one sifts down from the top
            size -= 1
            pos[u] = CLOSED
            if size:
                last, i = heap[size], 0
                while True:
                    low = 2 * i + 1
                    if low >= size:
                        break
                    if low + 1 < size and key[heap[low + 1]] < key[heap[low]]:
                        low += 1
                    if key[heap[low]] >= key[last]:
                        break
                    heap[i] = heap[low]
                    pos[heap[i]] = i
                    i = low
                heap[i], pos[last] = last, i
            if u == target:
                break
            ui, uj, du, cu = u // width, u % width, d[u], c[u]
            for m in range(len(di)):
                vi, vj = ui + di[m], uj + dj[m]
                if vi < 0 or vi >= height or vj < 0 or vj >= width:
                    continue
                v = vi * width + vj
                i = pos[v]
                if i == CLOSED:
                    continue
                nd = du + length[m] * 0.5 * (cu + c[v])
                if nd < d[v]:
                    d[v], p[v] = nd, u
                    a, b = abs(vi - ti), abs(vj - tj)
                    # octile distance on 8-neighbour grids; Euclidean with knight moves
                    kv = nd + scale * (max(a, b) + OCTILE * min(a, b) if king else np.hypot(a, b))
                    key[v] = kv
                    if i == UNSEEN:
                        i, size = size, size + 1
                    while i > 0:  # sift the cell up from its slot
                        parent = (i - 1) >> 1
                        if key[heap[parent]] <= kv:
                            break
                        heap[i] = heap[parent]
                        pos[heap[i]] = i
                        i = parent
                    heap[i], pos[v] = v, i


@njit(cache=True, nogil=True)
def trace_paths(nxt: np.ndarray, start: np.ndarray, out: np.ndarray) -> None:
    """Fill ``out`` (k, P) with the cells of the paths from ``start`` (k,) along ``nxt``
    (k, n); a path that ends early repeats its last cell."""
    for g in range(len(start)):
        cur = start[g]
        for t in range(out.shape[1]):
            out[g, t] = cur
            step = nxt[g, cur]
            if step >= 0:
                cur = step


@njit(cache=True, nogil=True)
def near_distance(
    occupied: np.ndarray,
    width: int,
    di: np.ndarray,
    dj: np.ndarray,
    gap: np.ndarray,
    out: np.ndarray,
) -> None:
    """Fill ``out`` (k, n) with each cell's distance to the nearest occupied cell of its grid
    (``occupied`` (k, n), rows of ``width``) among the offsets (``di``, ``dj``) at distances
    ``gap``; cells with none that near keep the value ``out`` holds."""
    k, n = occupied.shape
    height = n // width
    for g in range(k):
        for u in range(n):
            if not occupied[g, u]:
                continue
            ui, uj = u // width, u % width
            for m in range(len(di)):
                vi, vj = ui + di[m], uj + dj[m]
                if 0 <= vi < height and 0 <= vj < width:
                    v = vi * width + vj
                    if gap[m] < out[g, v]:
                        out[g, v] = gap[m]
