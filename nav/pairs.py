"""Start-goal pairs drawn in a world's free space, each with a route for the robot's radius.

An evaluation in a user's own world needs more than one route: :func:`draw_pairs` draws them
from a seed, uniformly over the free cells of a grid over the world, each start at least
``min_distance`` from its goal in a straight line and reachable from it along a path no longer
than ``max_route`` (the 16-neighbour shortest path of :class:`nav.planner.GridGraph` over the
cells clear by the robot's radius plus a margin).
"""

from __future__ import annotations

import numpy as np

from nav.planner import GridGraph
from navdoe.errors import InputError
from sim.geometry import StaticGeometry

CELL = 0.05  # m: the grid pairs are drawn on
MARGIN = 0.1  # m of free space around the robot's disc at a start or goal (as start_clearance)
TRIES_PER_PAIR = 50  # starts drawn per pair before giving up


def draw_pairs(
    geometry: StaticGeometry,
    radius: float,
    count: int,
    min_distance: float,
    max_route: float,
    seed: int = 0,
    margin: float = MARGIN,
    source: str = "--pairs",
) -> list[dict[str, list[float]]]:
    """``count`` pairs ``{"start": [x, y], "goal": [x, y]}`` in ``geometry`` (a
    ``sim.geometry.StaticGeometry``), both clear by ``radius + margin``, at least
    ``min_distance`` apart and joined by a path of at most ``max_route`` metres (m; points
    rounded to the centimetre). Raises InputError (naming ``source``) when the world holds fewer
    such pairs than asked for."""
    x0, y0, x1, y1 = geometry.bounds
    shape = (int(np.ceil((y1 - y0) / CELL)), int(np.ceil((x1 - x0) / CELL)))
    graph = GridGraph(shape, CELL, neighbours=16, origin=(x0, y0))
    cx, cy = graph.centres(np.arange(graph.size))
    cx, cy = np.round(cx, 2), np.round(cy, 2)
    free = geometry.clearance(cx, cy) >= radius + margin
    cells = np.flatnonzero(free)
    if not len(cells):
        raise InputError(source, None, f"a world with free space for the robot's disc "
                         f"(radius {radius:g} m + {margin:g} m; found none)")  # fmt: skip
    cost = np.where(free, 1.0, np.inf)
    rng = np.random.default_rng(seed)
    pairs: list[dict[str, list[float]]] = []
    for _ in range(count * TRIES_PER_PAIR):
        if len(pairs) == count:
            break
        start = int(rng.choice(cells))
        dist, _ = graph.search(cost[None], np.array([start]))
        far = np.hypot(cx - cx[start], cy - cy[start]) >= min_distance
        ok = np.flatnonzero(far & (dist[0] <= max_route) & free)
        if not len(ok):
            continue
        goal = int(rng.choice(ok))
        pairs.append({"start": [float(cx[start]), float(cy[start])],
                      "goal": [float(cx[goal]), float(cy[goal])]})  # fmt: skip
    if len(pairs) < count:
        raise InputError(source, None, f"{count} start-goal pairs at least {min_distance:g} m "
                         f"apart with a route of at most {max_route:g} m (found {len(pairs)} in "
                         f"{count * TRIES_PER_PAIR} tries)")  # fmt: skip
    return pairs
