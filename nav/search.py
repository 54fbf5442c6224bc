"""Best-first search on grids, compiled with numba: Dijkstra from a goal cell over k cost grids
at once, or A* toward a target cell that stops when the target is settled.

scipy's ``csgraph.dijkstra`` needs an edge-weight array per grid and searches the whole graph:
about 1-2 ms per 50 x 30 grid, where the navigator's budget is a few tens of microseconds per
replan (bench/bench_planner.py). This searches the cells directly, with the edge weight of
:mod:`nav.planner` (length x mean of the two cells' costs) and a binary heap with lazy deletion.
"""

from __future__ import annotations

import numpy as np
from numba import njit

OCTILE = np.sqrt(2.0) - 1.0  # a diagonal step is this much longer than a straight one


@njit(cache=True, nogil=True)
def _push(key: np.ndarray, node: np.ndarray, size: int, k: float, v: int) -> int:
    """Add (k, v) to the heap of ``size`` entries; its new size."""
    i = size
    key[i], node[i] = k, v
    while i > 0:
        parent = (i - 1) >> 1
        if key[parent] <= key[i]:
            break
        key[i], key[parent] = key[parent], key[i]
        node[i], node[parent] = node[parent], node[i]
        i = parent
    return size + 1


@njit(cache=True, nogil=True)
def _pop(key: np.ndarray, node: np.ndarray, size: int) -> int:
    """Remove the smallest entry (left in ``key[size - 1]``, ``node[size - 1]``); the new size."""
    size -= 1
    key[0], key[size] = key[size], key[0]
    node[0], node[size] = node[size], node[0]
    i = 0
    while True:
        left, right, low = 2 * i + 1, 2 * i + 2, i
        if left < size and key[left] < key[low]:
            low = left
        if right < size and key[right] < key[low]:
            low = right
        if low == i:
            return size
        key[i], key[low] = key[low], key[i]
        node[i], node[low] = node[low], node[i]
        i = low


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
    the cells of the path from it are exact, other cells an upper bound or ``inf``.
    """
    k, n = cost.shape
    height = n // width
    king = len(di) == 8  # the 8 neighbours only: the octile distance is a lower bound
    key = np.empty(len(di) * n + 1)  # a cell is pushed at most once per neighbour
    node = np.empty(len(di) * n + 1, dtype=np.int64)
    closed = np.zeros(n, dtype=np.bool_)
    for g in range(k):
        c, d, p = cost[g], dist[g], nxt[g]
        d[:] = np.inf
        p[:] = -1
        closed[:] = False
        target = targets[g]
        scale = 0.0
        if target >= 0:
            scale = np.inf
            for v in range(n):
                scale = min(scale, c[v])
            scale = cell * max(scale, 0.0) if np.isfinite(scale) else 0.0
        ti, tj = (target // width, target % width) if target >= 0 else (0, 0)
        goal = goals[g]
        d[goal] = 0.0
        size = _push(key, node, 0, 0.0, goal)
        while size:
            size = _pop(key, node, size)
            u = node[size]
            if closed[u]:
                continue
            closed[u] = True
            if u == target:
                break
            ui, uj = u // width, u % width
            for m in range(len(di)):
                vi, vj = ui + di[m], uj + dj[m]
                if vi < 0 or vi >= height or vj < 0 or vj >= width:
                    continue
                v = vi * width + vj
                if closed[v]:
                    continue
                nd = d[u] + length[m] * 0.5 * (c[u] + c[v])
                if nd < d[v]:
                    d[v] = nd
                    p[v] = u
                    h = 0.0
                    if target >= 0:
                        a, b = abs(vi - ti), abs(vj - tj)
                        # octile distance on 8-neighbour grids; Euclidean with knight moves
                        h = scale * (max(a, b) + OCTILE * min(a, b) if king else np.hypot(a, b))
                    size = _push(key, node, size, nd + h, v)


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
