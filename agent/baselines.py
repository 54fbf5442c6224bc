"""Two planners that set the scale of the learned agent, evaluated with the same protocol.

- :class:`DWA`: a Dynamic Window Approach planner (Fox, Burgard & Thrun 1997; the family of
  Nav2's DWB controller) that sees what the agent sees: the observation's LiDAR beams and goal
  distance/bearing, and drives with the agent's actions. Every action's arc is rolled out over a
  short horizon against the scan points (treated as static) and scored by heading to the goal,
  clearance and speed.
- :class:`Oracle`: a privileged planner that knows the map and the moving obstacles' future
  (``env.worlds.predict_obstacles``); it searches action sequences a few seconds ahead and picks the
  safe one that ends closest to the goal along the free space: the upper bound of a scenario.

Both act on all worlds at once (arrays over worlds x candidates; no loop over worlds).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from agent.config import TrainConfig
from agent.evaluate import EvalResult, ProgressFn, Stateless, evaluate
from agent.shield import ArcCheck, best_admissible
from nav.planner import free_space_cost
from navdoe.errors import InputError
from sim import kinematics
from sim.config import EnvConfig
from sim.geometry import point_clearance


@dataclass
class DWA(Stateless):
    """Dynamic Window Approach over the env's discrete actions, from the observation alone."""

    config: EnvConfig
    horizon: float = 2.0  # s: how far each action's arc is simulated
    samples: int = 8  # points along each arc
    heading_weight: float = 1.0
    clearance_weight: float = 8.0
    speed_weight: float = 0.2
    clearance_cap: float = 0.2  # m: clearance beyond this scores the same
    margin: float = 0.02  # m: an arc closer than radius + margin to a scan point is inadmissible
    lookahead: float = 0.4  # m: its waypoint under the map planner (farther, it stalls at corners)

    def __post_init__(self) -> None:
        self.arcs = ArcCheck(self.config, self.horizon, self.samples)
        self.speed = np.array([v for v, _ in self.config.action_table()]) / self.config.robot.v_max

    def __call__(self, obs: np.ndarray, env: Any = None) -> np.ndarray:
        cfg, arcs = self.config, self.arcs
        n_beams = cfg.lidar.n_beams
        clearance = arcs.clearance(obs)  # (N, A)
        goal_d = obs[:, n_beams].astype(np.float64) * cfg.goal_distance_max
        bearing = np.arctan2(obs[:, n_beams + 1], obs[:, n_beams + 2])
        gx, gy = (
            (goal_d * np.cos(bearing))[:, None, None],
            (goal_d * np.sin(bearing))[:, None, None],
        )
        to_goal = np.hypot(gx - arcs.arc_x, gy - arcs.arc_y)  # (N, A, K)
        ex, ey = arcs.arc_x[:, -1], arcs.arc_y[:, -1]
        err = kinematics.wrap_angle(np.arctan2(gy[..., 0] - ey, gx[..., 0] - ex) - arcs.end_theta)
        score = (
            self.heading_weight * (1 - np.abs(err) / np.pi)
            + self.clearance_weight * np.clip(clearance, 0, self.clearance_cap) / self.clearance_cap
            + self.speed_weight * self.speed
        )
        score = np.where(to_goal.min(-1) < cfg.goal_radius, score + 10.0, score)
        # boxed in, the clearest arc: with DWA's 2 s arcs that beats turning in place (E2-2
        # under the map planner: 89.5 % against 44.5 %, BENCHMARKS.md)
        return best_admissible(score, clearance, self.margin, clearance.argmax(-1))


class GridMap:
    """The free-space distance to ``goal`` (default the scenario's first) on a grid of the
    static map: Dijkstra (``nav.planner``, 16 neighbours) over the cells whose centre is at
    least ``radius`` from every static surface."""

    def __init__(
        self, scenario: Any, radius: float, cell: float = 0.02, goal: np.ndarray | None = None
    ) -> None:
        goal = scenario.goal if goal is None else goal
        self.graph, free = free_space_cost(scenario, radius, cell, goal)
        dist, _ = self.graph.search(free[None], np.atleast_1d(self.graph.cells(goal[0], goal[1])))
        self.unreachable = 10.0 * (scenario.width + scenario.height)
        self.cost_to_go = np.where(np.isfinite(dist[0]), dist[0], self.unreachable)

    def cost(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Free-space distance to the goal from points (nearest cell; unreachable: large)."""
        return self.cost_to_go[self.graph.cells(x, y)]


@dataclass
class Oracle(Stateless):
    """Privileged look-ahead planner: every sequence of ``len(segments)`` actions, the k-th held
    for ``segments[k]`` control periods, checked against the static map and the obstacles' exact
    future; the safe sequence that ends nearest the goal through free space wins (a sequence that
    reaches the goal: the sooner the better; one that hits something: the later the better)."""

    config: EnvConfig
    segments: tuple[int, ...] = (1, 2, 3)  # control periods each action of a sequence is held
    margin: float = 0.03  # m of extra clearance demanded from the moving obstacles
    wall_margin: float = 0.005  # m of extra clearance demanded from the static ones (exact)
    cell: float = 0.02  # m, grid of the static map

    def __post_init__(self) -> None:
        table = np.asarray(self.config.action_table(), dtype=np.float64)
        self.inc = kinematics.increments(table, self.config.dt)
        self.holds = np.asarray(self.segments, dtype=np.int64)
        # actions of one turn rate turn alike: their headings are computed once per sequence
        _, self.turn_of = np.unique(table[:, 1], return_inverse=True)
        self._maps: dict[tuple[str, int], tuple[GridMap, np.ndarray]] = {}

    def _map(self, scenario: Any, pair: int) -> tuple[GridMap, np.ndarray]:
        """The distance map to the goal of ``pair``, with the margin as a preference (a route
        clear by ``radius + margin`` if there is one, else one clear by the radius alone), and
        the static clearance at the centres of its cells."""
        key = (scenario.source, pair)
        if key not in self._maps:
            radius = self.config.robot.radius
            goal, start = scenario.goals[pair], scenario.starts[pair]
            grid = GridMap(scenario, radius + self.margin, self.cell, goal)
            if grid.cost(start[0], start[1]) >= grid.unreachable:
                grid = GridMap(scenario, radius, self.cell, goal)
            x, y = grid.graph.centres(np.arange(grid.graph.size))
            field = scenario.geometry.clearance(x, y).reshape(grid.graph.shape)
            self._maps[key] = grid, field
        return self._maps[key]

    def __call__(self, obs: np.ndarray, env: Any) -> np.ndarray:
        """Actions for every world of ``env`` (a ``sim.BatchedNavEnv`` or ``sim.NavEnv``)."""
        cfg, worlds, inc = self.config, env.worlds, self.inc
        sc = worlds.scenario
        steps = int(self.holds.sum())
        future = np.ascontiguousarray(
            np.stack([worlds.predict_obstacles((k + 1) * cfg.dt)[0] for k in range(steps)], axis=1)
        )
        pose = np.ascontiguousarray(worlds.robot_pose, np.float64)
        (bounds, boxes, segments, polygon_edges, circles, circle_index, circle_cells, grid_field,
         grid_params) = sc.geometry.arrays()  # fmt: skip
        out = np.empty(len(pose), dtype=np.intp)
        for pair in np.unique(worlds.pair):
            rows = np.flatnonzero(worlds.pair == pair)
            grid, field = self._map(sc, int(pair))
            (x0, y0), mine = grid.graph.origin, np.empty(len(rows), dtype=np.intp)
            _plan(
                pose[rows], self.holds, inc.chord, inc.half_turn, inc.turn, self.turn_of,
                future[rows], (sc.moving.radii + cfg.robot.radius + self.margin) ** 2,
                np.asarray(sc.goals[pair], float), cfg.goal_radius,
                cfg.robot.radius + self.wall_margin, bounds, boxes, segments, polygon_edges,
                circles, circle_index, circle_cells, grid_field, grid_params, field,
                grid.cost_to_go.reshape(grid.graph.shape), np.array([x0, y0, grid.graph.cell]),
                mine,
            )  # fmt: skip
            out[rows] = mine
        return out


HIT, GOAL = 1e6, -1e6  # score offsets: a sequence that hits, one that reaches the goal


@njit(cache=True, nogil=True)
def _plan(
    pose: np.ndarray,
    holds: np.ndarray,
    chord: np.ndarray,
    half_turn: np.ndarray,
    turn: np.ndarray,
    turn_of: np.ndarray,
    future: np.ndarray,
    radii2: np.ndarray,
    goal: np.ndarray,
    goal_radius: float,
    wall_radius: float,
    bounds: np.ndarray,
    boxes: np.ndarray,
    segments: np.ndarray,
    polygon_edges: np.ndarray,
    circles: np.ndarray,
    circle_index: np.ndarray,
    circle_cells: np.ndarray,
    grid_field: np.ndarray,
    grid_params: np.ndarray,
    field: np.ndarray,
    cost: np.ndarray,
    frame: np.ndarray,
    out: np.ndarray,
) -> None:
    """The :class:`Oracle`'s first action for robots at ``pose`` (N, 3) into ``out`` (N,).

    A depth-first search over the sequences in lexicographic order (the first of equal scores
    wins): level ``l`` holds its action for ``holds[l]`` periods of ``kinematics.advance``; a
    step hits when closer than ``wall_radius`` to the static geometry
    (``StaticGeometry.arrays``; ``field``, its clearance at the centres of the cells of
    ``cost``, settles most points without it) or than ``sqrt(radii2[m])`` to disc m at
    ``future`` (N, steps, M, 2), and reaches the goal within ``goal_radius``. The sequences
    below a step that hits or reaches the goal score as it does and are not simulated; the
    others score the free-space distance ``cost`` (h, w) of where they end (``frame``: the
    lower-left corner x0, y0 of its cells and their size). Actions of the same turn rate
    (``turn_of``) share their headings (computed once per sequence of turn rates)."""
    levels, n_actions, n_turns = len(holds), len(chord), turn_of.max() + 1
    first = np.zeros(levels + 1, dtype=np.int64)  # the step index each level starts at
    start = np.zeros(levels + 1, dtype=np.int64)  # where a level's headings start in the cache
    for lv in range(levels):
        first[lv + 1] = first[lv] + holds[lv]
        start[lv + 1] = start[lv] + n_turns ** (lv + 1) * holds[lv]
    cos_mid, sin_mid, heading = np.empty(start[-1]), np.empty(start[-1]), np.empty(start[-1])
    stamp = np.zeros(start[-1], dtype=np.int64)  # world + 1 whose headings an entry holds
    xs, ys, ths = np.empty(levels + 1), np.empty(levels + 1), np.empty(levels + 1)
    code = np.zeros(levels + 1, dtype=np.int64)  # the turn rates chosen so far, in base n_turns
    choice = np.zeros(levels, dtype=np.int64)
    h, w = cost.shape
    x0, y0, cell = frame[0], frame[1], frame[2]
    slack = 0.75 * cell  # farther than cell / sqrt(2) from a cell's centre: not in the cell
    near_goal = (goal_radius * 1.001) ** 2  # outside it, hypot's answer is known
    reach = 0.0  # m: the farthest any sequence drives, with some to spare
    for lv in range(levels):
        reach += holds[lv] * np.abs(chord).max()
    reach = reach * 1.01 + 1e-6
    near = np.empty(len(radii2), dtype=np.int64)
    for g in range(len(pose)):
        xs[0], ys[0], ths[0] = pose[g, 0], pose[g, 1], pose[g, 2]
        n_near = 0  # the discs a sequence may reach: within reach of the robot at some step
        for m in range(len(radii2)):
            for k in range(first[-1]):
                dx, dy = future[g, k, m, 0] - xs[0], future[g, k, m, 1] - ys[0]
                if dx * dx + dy * dy <= (reach + np.sqrt(radii2[m])) ** 2:
                    near[n_near] = m
                    n_near += 1
                    break
        best, best_action = np.inf, 0
        lv = 0
        choice[0] = 0
        while True:
            if choice[lv] == n_actions:  # every action of this level tried
                if lv == 0:
                    break
                lv -= 1
                choice[lv] += 1
                continue
            a = choice[lv]
            path = code[lv] * n_turns + turn_of[a]
            e = start[lv] + path * holds[lv]  # this level's headings in the cache
            if stamp[e] != g + 1:
                th = ths[lv]
                for t in range(holds[lv]):
                    mid = th + half_turn[a]
                    cos_mid[e + t], sin_mid[e + t] = np.cos(mid), np.sin(mid)
                    th = kinematics.wrap_angle(th + turn[a])
                    heading[e + t] = th
                stamp[e] = g + 1
            x, y = xs[lv], ys[lv]
            score = np.nan  # set where the sequences below end here
            for t in range(holds[lv]):
                k = first[lv] + t
                x, y = x + chord[a] * cos_mid[e + t], y + chord[a] * sin_mid[e + t]
                i, j = int(np.floor((y - y0) / cell)), int(np.floor((x - x0) / cell))
                if 0 <= i < h and 0 <= j < w and field[i, j] - slack >= wall_radius:
                    hit = False
                elif 0 <= i < h and 0 <= j < w and field[i, j] + slack < wall_radius:
                    hit = True
                else:
                    gap = point_clearance(x, y, bounds, boxes, segments, polygon_edges, circles,
                                          circle_index, circle_cells, grid_field, grid_params,
                                          wall_radius)  # fmt: skip
                    hit = gap < wall_radius
                for u in range(n_near):
                    if hit:
                        break
                    m = near[u]
                    dx, dy = x - future[g, k, m, 0], y - future[g, k, m, 1]
                    hit = dx * dx + dy * dy < radii2[m]
                if hit:
                    score = HIT - k
                    break
                gx, gy = goal[0] - x, goal[1] - y
                if gx * gx + gy * gy < near_goal and np.hypot(gx, gy) < goal_radius:
                    score = GOAL + k
                    break
            if np.isnan(score) and lv < levels - 1:  # go on with the next level's actions
                lv += 1
                xs[lv], ys[lv], ths[lv] = x, y, heading[e + holds[lv - 1] - 1]
                code[lv], choice[lv] = path, 0
                continue
            if np.isnan(score):
                i = min(max(int(np.floor((y - y0) / cell)), 0), h - 1)
                j = min(max(int(np.floor((x - x0) / cell)), 0), w - 1)
                score = cost[i, j]
            if score < best:
                best, best_action = score, choice[0]
            choice[lv] += 1
        out[g] = best_action


BASELINES = {"dwa": DWA, "oracle": Oracle}


def evaluate_baseline(
    name: str, config: TrainConfig, scenario: str | None = None, progress: ProgressFn | None = None
) -> EvalResult:
    """Evaluate baseline ``name`` (``dwa`` or ``oracle``) with the protocol of ``config.eval``."""
    if name not in BASELINES:
        raise InputError("baseline", name, f"one of {', '.join(BASELINES)}")
    return evaluate(BASELINES[name](config.env), config, scenario, progress=progress)
