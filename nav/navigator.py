"""The navigator: online map + global planner around a local policy, for N worlds at once.

Every step it adds each world's scan (at its odometry pose) to that world's occupancy map (its
moving returns, within ``moving_range``, for that scan alone: :mod:`nav.moving`), replans the
worlds whose path is stale, and hands the local policy the observation with the goal
replaced by a waypoint ``lookahead`` metres along the path. A plan is an A* search from the goal
toward the robot's cell over the world's grid (``nav.planner.GridGraph.search``); a cell's cost
grows near obstacles seen occupied, cells within the robot's radius of one are blocked (crossed
only if nothing else is known), and occupied cells more so.

A world replans when its episode begins, when a newly seen obstacle blocks its path within two
``lookahead`` ahead (at most every ``replan_gap`` steps), when its robot has strayed more than
``lookahead`` from the path, and every ``replan_every`` steps (cells seen free may open a
shorter way, obstacles seen farther ahead may block this one).
The periodic replan keeps the current path unless the new one is cheaper by ``HYSTERESIS`` on
the new map (two routes of about the same cost would otherwise take turns as the robot moves
between them).

:class:`MapNavigator` does all this from arrays (poses, scans of any beam layout, a grid over any
extent): the robot (:mod:`robot.decision`) drives it from /scan and /odom; :class:`Navigator` is
it on a simulator env's arena, around a local policy.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numba import njit

from nav.config import NavConfig
from nav.moving import MovingReturns
from nav.occupancy import OccupancyMap
from nav.planner import GridGraph
from sim.lidar import beam_angles

BLOCKED_COST = 1e3  # cost of a cell within the robot's radius of an obstacle: crossed only if
# no other way is known (a robot already that close to a wall, a passage narrower than the map)
OCCUPIED_COST = 1e6  # of a cell seen occupied: a path crosses one only where nothing else is known
PLAN_CELLS = 1 << 22  # cells of the cost grids planned at once (their arrays: 8 bytes a cell)
HYSTERESIS = 0.3  # a periodic replan changes route only for one this much cheaper (cost ~ m)

Policy = Callable[[np.ndarray, Any], np.ndarray]


class MapNavigator:
    """The navigator's core for N worlds, from arrays alone: the occupancy maps, plans and
    waypoints over the grid ``extent`` ``(x0, y0, x1, y1)`` (m) toward ``goal`` ((x, y), or
    (N, 2): one per world), from scans of ``beam_angles`` (any count and field of view) at
    odometry poses.

    ``walls``: the extent is the arena, walled (the simulator); else its edge is unknown (a
    robot: see :func:`square_extent`). ``first_episode_only``: worlds after their first episode
    are left unplanned. ``track_angles``: the angles of the scans whose moving returns are sought
    (``config.moving_range`` > 0; :meth:`update`'s ``track_scan``), if not the map's own; every
    map beam's angle must be one of them. Attributes for pictures and checks (world index
    first): ``map.occupied`` (N, H * W), ``path`` (N, P, 2) the planned paths (m), ``waypoint``
    (N, 2), ``replans`` (N,) counts; ``live`` (N,) the worlds planned at the last
    :meth:`update`.
    """

    def __init__(
        self,
        config: NavConfig,
        num_worlds: int,
        extent: tuple[float, float, float, float],
        goal: tuple[float, float] | np.ndarray,
        beam_angles: np.ndarray,
        range_max: float,
        robot_radius: float,
        walls: bool = True,
        first_episode_only: bool = False,
        track_angles: np.ndarray | None = None,
    ) -> None:
        self.config = config
        self.first_episode_only = first_episode_only  # later episodes get the goal, unplanned
        x0, y0, x1, y1 = extent
        res = config.resolution
        shape = (int(np.ceil((y1 - y0) / res)), int(np.ceil((x1 - x0) / res)))
        self.graph = GridGraph(shape, res, origin=(x0, y0))
        n = num_worlds
        self.map = OccupancyMap(n, self.graph, beam_angles, range_max, config.clear_range)
        self.goal = np.broadcast_to(np.asarray(goal, dtype=np.float64), (num_worlds, 2)).copy()
        self.goal_cell = self.graph.cells(self.goal[:, 0], self.goal[:, 1]).astype(np.int64)
        self.robot_radius = robot_radius
        self.blocked_radius = robot_radius + res / 2  # a hit lies anywhere in its cell
        self.max_cells = 2 * (shape[0] + shape[1])
        self.path = np.zeros((n, self.max_cells, 2))
        self._arc = np.zeros((n, self.max_cells))  # arc length along each path (m)
        self._open = np.zeros((n, self.max_cells), dtype=bool)  # path points clear when planned
        self._progress = np.zeros(n, dtype=np.intp)  # path index nearest the robot
        self._since = np.zeros(n, dtype=np.int64)  # steps since the last plan
        self.waypoint = np.zeros((n, 2))
        self.replans = np.zeros(n, dtype=np.int64)
        self._episodes = np.zeros(n, dtype=np.int64)  # episodes begun in each world
        self.live = np.ones(n, dtype=bool)
        x, y = self.graph.centres(np.arange(self.graph.size))
        self._border = (  # distance to the arena walls
            np.minimum.reduce([x - x0, y - y0, x1 - x, y1 - y])
            if walls
            else np.full(self.graph.size, np.inf)
        )
        self._window = int(np.ceil(2 * config.lookahead / res)) + 2  # path points checked
        self.moving: MovingReturns | None = None
        if config.moving_range > 0:
            track = np.asarray(beam_angles if track_angles is None else track_angles, np.float64)
            self.moving = MovingReturns(n, track, range_max, config.moving_range)
            turn = np.mod(np.asarray(beam_angles)[:, None] - track[None], 2 * np.pi)
            self._beam_of = np.minimum(turn, 2 * np.pi - turn).argmin(axis=1)  # map beam -> track

    STATE = ("path", "waypoint", "replans", "_arc", "_open", "_progress", "_since", "_episodes")

    def get_state(self) -> dict[str, np.ndarray]:
        """Copies of every array the navigator's next steps depend on (for a checkpoint)."""
        state = {k: getattr(self.map, k).copy() for k in self.map.LAYERS}
        if self.moving is not None:
            state |= {f"moving_{k}": v for k, v in self.moving.get_state().items()}
        return state | {k: getattr(self, k).copy() for k in self.STATE}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore :meth:`get_state`'s arrays (of a navigator with the same settings)."""
        for k in self.map.LAYERS:
            getattr(self.map, k)[...] = state[k]
        if self.moving is not None:
            prefix = "moving_"
            self.moving.set_state(
                {k[len(prefix) :]: v for k, v in state.items() if k.startswith(prefix)}
            )
        for k in self.STATE:
            getattr(self, k)[...] = state[k]

    def keep(self, rows: np.ndarray) -> None:
        """Go on with worlds ``rows`` alone (their maps, plans and counters), as the env does."""
        self.map.keep(rows)
        if self.moving is not None:
            self.moving.keep(rows)
        for k in (*self.STATE, "live", "goal", "goal_cell"):
            setattr(self, k, getattr(self, k)[rows])

    def update(
        self,
        pose: np.ndarray,
        ranges: np.ndarray,
        fresh: np.ndarray,
        track_scan: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> np.ndarray:
        """Add the scans ``ranges`` (N, B) taken at ``pose`` (N, 3) to the maps (``fresh`` (N,):
        the worlds whose episode begins, their maps forgotten first; ``track_scan(rows)``: the
        scans (k, P) at ``track_angles`` of worlds ``rows`` in which moving returns are sought,
        if not ``ranges``), replan the worlds whose path is stale; the waypoints (N, 2) of the
        worlds :attr:`live` (the others' are stale)."""
        self._episodes += fresh
        if fresh.any():
            self.map.clear(np.flatnonzero(fresh))
            if self.moving is not None:
                self.moving.forget(np.flatnonzero(fresh))
        live = self._episodes <= 1 if self.first_episode_only else np.ones(len(pose), bool)
        self.live = live
        idx = np.flatnonzero(live)
        moving = None
        if self.moving is not None:
            track = ranges[idx] if track_scan is None else track_scan(idx)
            moving = self.moving.flags(idx, pose[idx], track)[:, self._beam_of]
        hit_pos, hit_cells = self.map.update(idx, pose[idx], ranges[idx], moving)
        hit_world = idx[hit_pos]
        self._since += 1
        urgent = fresh & live
        urgent[idx[self._strayed(idx, pose[idx])]] = True
        blocked = np.unique(hit_world[self._on_path(hit_world, hit_cells)])
        urgent[blocked[self._since[blocked] >= self.config.replan_gap]] = True
        periodic = live & ~urgent & (self._since >= self.config.replan_every)
        if urgent.any() or periodic.any():
            replan = np.flatnonzero(urgent | periodic)
            self._plan(replan, pose, keep_cheap=periodic[replan])
        self._advance(idx, pose[idx])
        return self.waypoint

    def _cost(self, idx: np.ndarray) -> np.ndarray:
        """Cell costs (k, H * W) of worlds ``idx``: 1 in the open, rising by ``safety_cost``
        toward the robot's radius from an obstacle, ``BLOCKED_COST`` within it and
        ``OCCUPIED_COST`` on it."""
        cfg = self.config
        margin = max(cfg.safety_margin, 1e-9)
        # distance to the nearest occupied cell of the same world, where it matters
        cost = self.graph.near_distance(self.map.occupied_in(idx), self.blocked_radius + margin)
        _costs(cost, self._border + self.graph.cell / 2, self.blocked_radius, margin,
               cfg.safety_cost)  # fmt: skip
        return cost

    def _plan(
        self, idx: np.ndarray, pose: np.ndarray, keep_cheap: np.ndarray | None = None
    ) -> None:
        """New paths for worlds ``idx`` from their robots' cells to the goal; where
        ``keep_cheap`` (per world of ``idx``), the current path stays unless the new one is
        cheaper by ``HYSTERESIS`` on the new map. Worlds are planned in chunks of at most
        :data:`PLAN_CELLS` cells in all (a big map's cost grids are large)."""
        chunk = max(1, PLAN_CELLS // self.graph.size)
        for first in range(0, len(idx), chunk):
            part = slice(first, first + chunk)
            self._plan_chunk(idx[part], pose, None if keep_cheap is None else keep_cheap[part])

    def _plan_chunk(
        self, idx: np.ndarray, pose: np.ndarray, keep_cheap: np.ndarray | None
    ) -> None:
        """:meth:`_plan` for the worlds ``idx`` of one chunk."""
        cost = self._cost(idx)
        start = self.graph.cells(pose[idx, 0], pose[idx, 1])
        cost[np.arange(len(idx)), start] = 1.0  # the robot stands where it stands
        dist, nxt = self.graph.search(cost, self.goal_cell[idx], targets=start)
        self.replans[idx] += 1
        self._since[idx] = 0
        if keep_cheap is not None and keep_cheap.any():
            cheap = np.flatnonzero(keep_cheap)
            keep = np.zeros(len(idx), dtype=bool)
            keep[cheap] = (
                self._remaining_cost(idx[cheap], cost[cheap])
                <= dist[cheap, start[cheap]] + HYSTERESIS
            )
            idx, cost, start, nxt = idx[~keep], cost[~keep], start[~keep], nxt[~keep]
        cells = self.graph.trace(nxt, start, self.max_cells)
        (x0, y0), res = self.graph.origin, self.graph.cell
        _store_paths(
            cells, cost, np.asarray(idx, np.int64), pose[idx, 0], pose[idx, 1], self.goal_cell,
            self.goal, x0, y0, res, self.graph.shape[1], self.path, self._open, self._arc,
        )  # fmt: skip
        self._progress[idx] = 0

    def _remaining_cost(self, idx: np.ndarray, cost: np.ndarray) -> np.ndarray:
        """Cost (k,) of the rest of the current paths of worlds ``idx`` on the cost grids
        ``cost`` (k, H * W), as the search counts it; ``inf`` for a path that does not end at
        the goal."""
        path, ahead = self.path[idx], np.arange(self.max_cells) >= self._progress[idx, None]
        cells = self.graph.cells(path[..., 0], path[..., 1])
        c = cost[np.arange(len(idx))[:, None], cells]
        centres = np.stack(self.graph.centres(cells), axis=-1)
        seg = np.hypot(*np.diff(centres, axis=1).transpose(2, 0, 1)) * 0.5 * (c[:, 1:] + c[:, :-1])
        total = (seg * ahead[:, 1:]).sum(axis=1)
        return np.where(cells[:, -1] == self.goal_cell[idx], total, np.inf)

    def _strayed(self, idx: np.ndarray, pose: np.ndarray) -> np.ndarray:
        """Which robots of worlds ``idx`` (at ``pose``) are farther than ``lookahead`` from
        their path ahead."""
        return self._nearest_ahead(idx, pose)[1] > self.config.lookahead

    def _nearest_ahead(self, idx: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The path index (k,) nearest the robots of worlds ``idx`` (at ``pose``) among the
        ``_window`` points from their progress on (the first of equals), and its distance."""
        at, gap = np.empty(len(idx), dtype=np.int64), np.empty(len(idx))
        _nearest_ahead(
            self.path, self._progress, self._window, np.asarray(idx, np.int64),
            np.ascontiguousarray(pose[:, 0]), np.ascontiguousarray(pose[:, 1]), at, gap,
        )  # fmt: skip
        return at, gap

    def _on_path(self, pos: np.ndarray, cells: np.ndarray) -> np.ndarray:
        """Which newly occupied cells (in worlds ``pos``) lie within the robot's radius of the
        path ahead where it was clear when planned (a path already through a tight spot keeps
        its plan)."""
        cx, cy = self.graph.centres(cells)
        out = np.zeros(len(pos), dtype=bool)
        _blocks_path(
            np.asarray(pos, np.int64), cx, cy, self.path, self._open, self._progress,
            self._window, self.robot_radius, out,
        )  # fmt: skip
        return out

    def _advance(self, idx: np.ndarray, pose: np.ndarray) -> None:
        """Move the progress of worlds ``idx`` to their path point nearest the robot (never
        back) and put their waypoints ``lookahead`` metres further along the path."""
        self._progress[idx] = self._nearest_ahead(idx, pose)[0]
        _waypoints(self.path, self._arc, self._progress, np.asarray(idx, np.int64),
                   self.config.lookahead, self.waypoint)  # fmt: skip


@njit(cache=True, nogil=True)
def _nearest_ahead(
    path: np.ndarray,
    progress: np.ndarray,
    window: int,
    idx: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    at: np.ndarray,
    gap: np.ndarray,
) -> None:
    """Into ``at[q]`` the index of the point of world ``idx[q]``'s ``path`` (N, P, 2) nearest
    (``x[q]``, ``y[q]``) among the ``window`` from its ``progress`` on (the last point repeated
    past the end; the first of equals), into ``gap[q]`` its distance."""
    last = path.shape[1] - 1
    for q in range(len(idx)):
        w = idx[q]
        best, nearest = np.inf, progress[w]
        for t in range(window):
            i = min(progress[w] + t, last)
            d = np.hypot(path[w, i, 0] - x[q], path[w, i, 1] - y[q])
            if d < best:
                best, nearest = d, i
        at[q], gap[q] = nearest, best


@njit(cache=True, nogil=True)
def _waypoints(
    path: np.ndarray,
    arc: np.ndarray,
    progress: np.ndarray,
    idx: np.ndarray,
    lookahead: float,
    waypoint: np.ndarray,
) -> None:
    """Set the waypoint of each world ``idx[q]`` to its first path point at least ``lookahead``
    further along the path (``arc`` (N, P), never decreasing) than its ``progress``, or the
    path's last point."""
    last = path.shape[1] - 1
    for w in idx:
        target = arc[w, progress[w]] + lookahead
        k = 0
        while k < last and arc[w, k] < target:
            k += 1
        waypoint[w, 0], waypoint[w, 1] = path[w, k, 0], path[w, k, 1]


@njit(cache=True, nogil=True)
def _store_paths(
    cells: np.ndarray,
    cost: np.ndarray,
    idx: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    goal_cell: np.ndarray,
    goal: np.ndarray,
    x0: float,
    y0: float,
    res: float,
    width: int,
    path: np.ndarray,
    clear: np.ndarray,
    arc: np.ndarray,
) -> None:
    """Store the planned ``cells`` (k, P) of worlds ``idx`` as their ``path`` (cell centres from
    the robot at (``x``, ``y``), exactly the world's ``goal`` (N, 2) at its ``goal_cell``), which of
    its cells were ``clear`` (below :data:`BLOCKED_COST` on the grids ``cost`` (k, H * W)), and
    the ``arc`` length along it."""
    for q in range(len(idx)):
        w = idx[q]
        for t in range(cells.shape[1]):
            v = cells[q, t]
            if t == 0:
                px, py = x[q], y[q]
            elif v == goal_cell[w]:
                px, py = goal[w, 0], goal[w, 1]
            else:
                px, py = x0 + (v % width + 0.5) * res, y0 + (v // width + 0.5) * res
            clear[w, t] = cost[q, v] < BLOCKED_COST
            arc[w, t] = 0.0 if t == 0 else arc[w, t - 1] + np.hypot(px - path[w, t - 1, 0],
                                                                     py - path[w, t - 1, 1])
            path[w, t, 0], path[w, t, 1] = px, py


@njit(cache=True, nogil=True)
def _costs(
    dist: np.ndarray, border: np.ndarray, blocked: float, margin: float, rise: float
) -> None:
    """Turn ``dist`` (k, n), each cell's distance to the nearest occupied cell (or to the arena's
    walls, ``border`` (n,), when nearer), into the cell's cost in place: :data:`OCCUPIED_COST`
    at 0, :data:`BLOCKED_COST` below ``blocked``, else 1 plus ``rise`` times how far (0-1) the
    cell lies inside the ``margin`` beyond ``blocked``."""
    k, n = dist.shape
    for g in range(k):
        for v in range(n):
            d = min(dist[g, v], border[v])
            if d == 0:
                dist[g, v] = OCCUPIED_COST
            elif d < blocked:
                dist[g, v] = BLOCKED_COST
            else:
                dist[g, v] = 1.0 + rise * min(max((blocked + margin - d) / margin, 0.0), 1.0)


@njit(cache=True, nogil=True)
def _blocks_path(
    world: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    path: np.ndarray,
    clear: np.ndarray,
    progress: np.ndarray,
    window: int,
    radius: float,
    out: np.ndarray,
) -> None:
    """Set ``out[q]`` where the point (``x[q]``, ``y[q]``) of world ``world[q]`` lies within
    ``radius`` of one of that world's ``path`` points (N, P, 2) that were ``clear`` (N, P), among
    the ``window`` from its ``progress`` on, the first left out."""
    last = path.shape[1] - 1
    for q in range(len(world)):
        w = world[q]
        for t in range(1, window):
            i = min(progress[w] + t, last)
            if clear[w, i]:
                dx, dy = path[w, i, 0] - x[q], path[w, i, 1] - y[q]
                if dx * dx + dy * dy < radius * radius:
                    out[q] = True
                    break


def square_extent(
    start: tuple[float, float], goal: tuple[float, float], margin: float
) -> tuple[float, float, float, float]:
    """The map extent ``(x0, y0, x1, y1)`` of a robot that knows no arena: the square around
    the bounding box of ``start`` and ``goal``, ``margin`` metres beyond it on every side."""
    (sx, sy), (gx, gy) = start, goal
    half = 0.5 * max(abs(gx - sx), abs(gy - sy)) + margin
    cx, cy = 0.5 * (sx + gx), 0.5 * (sy + gy)
    return cx - half, cy - half, cx + half, cy + half


class Navigator(MapNavigator):
    """Wraps a local ``policy(obs, env) -> actions`` for the worlds of ``env`` (a
    ``sim.BatchedNavEnv`` or ``sim.NavEnv``): the policy sees a waypoint in place of the goal.
    The map spans the arena (its walls known); attributes as :class:`MapNavigator`'s. A policy
    with a ``lookahead`` attribute of its own (DWA's) gets its waypoints that far ahead in place
    of ``config.lookahead`` (the learned planner's)."""

    def __init__(
        self, policy: Policy, config: NavConfig, env: Any, first_episode_only: bool = False
    ) -> None:
        cfg, sc = env.config, env.scenario
        own = getattr(policy, "lookahead", None)
        if own is not None:
            config = config.model_copy(update={"lookahead": own})
        super().__init__(
            config,
            len(env.robot_pose),
            sc.bounds,
            env.goals,
            beam_angles(cfg.lidar.n_beams),
            cfg.lidar.range_max,
            cfg.robot.radius,
            walls=True,
            first_episode_only=first_episode_only,
            track_angles=beam_angles(config.shield_beams) if config.shield_beams else None,
        )
        self.dense_beams = config.shield_beams  # the scanner's samples, to track moving returns
        self.policy = policy
        self.n_beams, self.goal_distance_max = cfg.lidar.n_beams, cfg.goal_distance_max

    def __call__(self, obs: np.ndarray, env: Any) -> np.ndarray:
        """Actions of the local policy for the observations with the goal replaced."""
        return self.policy(self.rewrite(obs, env), env)

    def keep(self, rows: np.ndarray) -> None:
        """Go on with worlds ``rows`` alone, and so does the local policy (which must define
        ``keep``: ``agent.evaluate.compactable`` checks it before an evaluation drops worlds)."""
        super().keep(rows)
        self.policy.keep(rows)  # type: ignore[attr-defined]

    def rewrite(self, obs: np.ndarray, env: Any) -> np.ndarray:
        """Update the maps and plans from ``env``'s scans and poses; ``obs`` with the goal
        distance and bearing of each world replaced by those of its waypoint."""
        pose = env.robot_pose
        dense = None
        if self.dense_beams:
            dense = lambda rows: env.worlds.dense_scan(rows, self.dense_beams)  # noqa: E731
        self.update(pose, env.ranges, env.episode_steps == 0, dense)
        idx = np.flatnonzero(self.live)
        out = obs.copy()
        wx, wy = self.waypoint[idx, 0] - pose[idx, 0], self.waypoint[idx, 1] - pose[idx, 1]
        bearing = np.arctan2(wy, wx) - pose[idx, 2]
        b = self.n_beams
        out[idx, b] = np.minimum(np.hypot(wx, wy) / self.goal_distance_max, 1.0)
        out[idx, b + 1], out[idx, b + 2] = np.sin(bearing), np.cos(bearing)
        return out


def navigated(
    policy: Policy, config: NavConfig, first_episode_only: bool = False
) -> Callable[[Any], Policy]:
    """A factory of the policy to run in an env: ``policy`` itself for ``planner: none``, else
    a fresh :class:`Navigator` around it (one per env: it holds that env's maps)."""
    if config.planner == "none":
        return lambda env: policy
    return lambda env: Navigator(policy, config, env, first_episode_only)
