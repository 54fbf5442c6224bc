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

from agent.config import TrainConfig
from agent.evaluate import EvalResult, ProgressFn, Stateless, evaluate
from agent.shield import ArcCheck, best_admissible
from nav.planner import free_space_cost
from navdoe.errors import InputError
from sim import kinematics
from sim.config import EnvConfig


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
    """The free-space distance to the goal on a grid of the static map: Dijkstra
    (``nav.planner``, 16 neighbours) over the cells whose centre is at least ``radius`` from
    every static surface."""

    def __init__(self, scenario: Any, radius: float, cell: float = 0.02) -> None:
        self.graph, free = free_space_cost(scenario, radius, cell)
        goal = self.graph.cells(scenario.goal[0], scenario.goal[1])
        dist, _ = self.graph.search(free[None], np.atleast_1d(goal))
        self.unreachable = 10.0 * (scenario.width + scenario.height)
        self.cost_to_go = np.where(np.isfinite(dist[0]), dist[0], self.unreachable)

    def cost(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Free-space distance to the goal from points (nearest cell; unreachable: large)."""
        return self.cost_to_go[self.graph.cells(x, y)]


@dataclass
class Oracle(Stateless):
    """Privileged look-ahead planner: every sequence of ``len(segments)`` actions, the k-th held
    for ``segments[k]`` control periods, checked against the static map and the obstacles' exact
    future; the safe sequence that ends nearest the goal through free space wins."""

    config: EnvConfig
    segments: tuple[int, ...] = (1, 2, 3)  # control periods each action of a sequence is held
    margin: float = 0.03  # m of extra clearance demanded from the moving obstacles
    wall_margin: float = 0.005  # m of extra clearance demanded from the static ones (exact)
    cell: float = 0.02  # m, grid of the static map

    def __post_init__(self) -> None:
        table = np.asarray(self.config.action_table(), dtype=np.float64)
        choices = np.stack(
            np.meshgrid(*[np.arange(len(table))] * len(self.segments), indexing="ij")
        )
        choices = choices.reshape(len(self.segments), -1).T  # (S, segments)
        self.sequences = np.repeat(choices, self.segments, axis=1)  # (S, steps)
        self.steps = self.sequences.shape[1]
        self.inc = kinematics.increments(table, self.config.dt)
        # the sequences share prefixes: step k is simulated once per distinct prefix of length
        # k + 1 (``self.actions[k]``), which continues prefix ``self.parents[k]`` of step k - 1
        self.actions, self.parents = [], []
        previous = np.zeros((1, 0), dtype=np.intp)
        for k in range(self.steps):
            prefixes = np.unique(self.sequences[:, : k + 1], axis=0)
            index = {tuple(p): i for i, p in enumerate(previous)}
            self.parents.append(np.array([index[tuple(p[:k])] for p in prefixes]))
            self.actions.append(prefixes[:, k])
            previous = prefixes
        self.sequences = previous  # the same sequences, in the order of the last step's prefixes
        self._maps: dict[str, GridMap] = {}

    def _map(self, scenario: Any) -> GridMap:
        """The distance map, with the margin as a preference: a route clear by ``radius +
        margin`` if there is one, else one clear by the radius alone."""
        if scenario.source not in self._maps:
            radius = self.config.robot.radius
            grid = GridMap(scenario, radius + self.margin, self.cell)
            if grid.cost(scenario.start[0], scenario.start[1]) >= grid.unreachable:
                grid = GridMap(scenario, radius, self.cell)
            self._maps[scenario.source] = grid
        return self._maps[scenario.source]

    def __call__(self, obs: np.ndarray, env: Any) -> np.ndarray:
        """Actions for every world of ``env`` (a ``sim.BatchedNavEnv`` or ``sim.NavEnv``)."""
        cfg, worlds = self.config, env.worlds
        pose = worlds.robot_pose
        x, y, th = (pose[:, k : k + 1] for k in range(3))
        radii = worlds.scenario.moving.radii + cfg.robot.radius + self.margin
        goal = worlds.scenario.goal
        never = self.steps + 1
        first_hit = first_goal = np.full((len(pose), 1), never)
        for k, (parent, action) in enumerate(zip(self.parents, self.actions)):
            x, y, th = kinematics.advance(
                x[:, parent], y[:, parent], th[:, parent], self.inc, action
            )
            first_hit, first_goal = first_hit[:, parent], first_goal[:, parent]
            hit = worlds.scenario.geometry.clearance(x, y) < cfg.robot.radius + self.wall_margin
            if len(radii):
                pos, _ = worlds.predict_obstacles((k + 1) * cfg.dt)  # (N, M, 2)
                dx = x[..., None] - pos[:, None, :, 0]
                dy = y[..., None] - pos[:, None, :, 1]
                hit |= (dx * dx + dy * dy < radii**2).any(-1)
            at_goal = np.hypot(goal[0] - x, goal[1] - y) < cfg.goal_radius
            first_hit = np.where(hit & (first_hit == never), k, first_hit)
            first_goal = np.where(at_goal & (first_goal == never) & (first_hit > k), k, first_goal)
        score = np.where(
            first_goal < never,
            -1e6 + first_goal,
            np.where(first_hit < never, 1e6 - first_hit, self._map(worlds.scenario).cost(x, y)),
        )
        return self.sequences[score.argmin(-1), 0]


BASELINES = {"dwa": DWA, "oracle": Oracle}


def evaluate_baseline(
    name: str, config: TrainConfig, scenario: str | None = None, progress: ProgressFn | None = None
) -> EvalResult:
    """Evaluate baseline ``name`` (``dwa`` or ``oracle``) with the protocol of ``config.eval``."""
    if name not in BASELINES:
        raise InputError("baseline", name, f"one of {', '.join(BASELINES)}")
    return evaluate(BASELINES[name](config.env), config, scenario, progress=progress)
