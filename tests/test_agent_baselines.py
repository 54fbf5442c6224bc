"""The baseline planners: free-space distances, DWA's choices on hand-built scans, and the
privileged planner's success on the training scenario."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from agent.baselines import DWA, GridMap, Oracle
from agent.config import TrainConfig, resolve_config
from agent.envs import batched_env
from agent.evaluate import eval_env_config, evaluate
from sim import kinematics
from sim.scenario import parse_scenario

OPEN = {
    "name": "open",
    "arena": {"width": 3.0, "height": 2.0},
    "start": [0.5, 0.5],
    "goal": [2.5, 1.5],
    "static": [],
    "moving": [],
}


def test_free_space_distance_is_euclidean_in_an_open_arena():
    grid = GridMap(parse_scenario(OPEN), radius=0.1)
    x, y = np.array([0.5, 2.5, 1.0, 2.8]), np.array([0.5, 0.3, 1.5, 1.8])
    euclid = np.hypot(2.5 - x, 1.5 - y)
    cost = grid.cost(x, y)
    # an 8-neighbour grid path is at most 8.3% longer than the straight line (plus a cell)
    assert np.all(cost >= euclid - 0.03) and np.all(cost <= 1.083 * euclid + 0.03)


def test_free_space_distance_goes_around_a_wall():
    walled = {**OPEN, "static": [{"type": "rect", "min": [1.4, 0.0], "max": [1.6, 1.6]}]}
    grid = GridMap(parse_scenario(walled), radius=0.1)
    # from (1.0, 0.3) the straight line to (2.5, 1.5) crosses the wall; around its top end
    # (1.5, 1.7) the path is at least |p - corner| + |corner - goal|
    around = np.hypot(0.5, 1.4) + np.hypot(1.0, 0.2)
    assert grid.cost(1.0, 0.3) >= around - 0.03


def _obs(
    config: TrainConfig, front_range: float | None, goal_distance: float, bearing: float
) -> np.ndarray:
    lid = config.env.lidar
    ranges = np.full(lid.n_beams, lid.range_max)
    if front_range is not None:
        ranges[[0, 1, -1]] = front_range  # beams straight ahead and either side of it
    goal = [goal_distance / config.env.goal_distance_max, np.sin(bearing), np.cos(bearing)]
    return np.concatenate([ranges / lid.range_max, goal])[None].astype(np.float32)


def test_dwa_drives_straight_to_a_visible_goal_and_turns_away_from_a_wall():
    config = TrainConfig()
    dwa = DWA(config.env)
    table = config.env.action_table()
    straight = [i for i, (v, w) in enumerate(table) if w == 0]
    assert dwa(_obs(config, None, 2.0, 0.0))[0] in straight
    assert dwa(_obs(config, 0.3, 2.0, 0.0))[0] not in straight
    # a goal to the left is approached by turning left (w > 0)
    assert table[dwa(_obs(config, None, 2.0, 1.2))[0]][1] > 0


@pytest.mark.parametrize("planner, minimum", [(Oracle, 0.95), (DWA, 0.8)])
def test_planners_reach_the_goal_on_train(planner, minimum):
    config = resolve_config({}, {"eval.episodes": 100, "eval.repeats": 1})
    result = evaluate(planner(config.env), config, scenario="train")
    assert result.repeats.successes[0] >= minimum * 100


def _brute_force_oracle(oracle: Oracle, env) -> np.ndarray:
    """Every one of the oracle's action sequences simulated step by step on its own, scored as
    Oracle's docstring says; the first action of the first best one."""
    cfg, worlds = oracle.config, env.worlds
    sc, n_actions = worlds.scenario, len(cfg.action_table())
    grid, _ = oracle._map(sc, 0)
    pose, never = worlds.robot_pose, 99
    radii = sc.moving.radii + cfg.robot.radius + oracle.margin
    steps = sum(oracle.segments)
    future = [worlds.predict_obstacles((k + 1) * cfg.dt)[0] for k in range(steps)]
    scores = []
    for seq in itertools.product(range(n_actions), repeat=len(oracle.segments)):
        actions = np.repeat(seq, oracle.segments)
        x, y, th = pose[:, 0], pose[:, 1], pose[:, 2]
        hit_at = goal_at = np.full(len(pose), never)
        for k, a in enumerate(actions):
            x, y, th = kinematics.advance(x, y, th, oracle.inc, np.full(len(pose), a))
            gap = np.hypot(x[:, None] - future[k][..., 0], y[:, None] - future[k][..., 1])
            hit = (sc.geometry.clearance(x, y) < cfg.robot.radius + oracle.wall_margin) | (
                gap < radii
            ).any(-1)
            hit_at = np.where(hit & (hit_at == never) & (goal_at == never), k, hit_at)
            at_goal = np.hypot(sc.goal[0] - x, sc.goal[1] - y) < cfg.goal_radius
            goal_at = np.where(at_goal & (goal_at == never) & (hit_at == never), k, goal_at)
        scores.append(
            np.where(goal_at < never, -1e6 + goal_at,
                     np.where(hit_at < never, 1e6 - hit_at, grid.cost(x, y)))
        )  # fmt: skip
    first = np.array(list(itertools.product(range(n_actions), repeat=len(oracle.segments))))[:, 0]
    return first[np.argmin(np.stack(scores, axis=1), axis=1)]


@pytest.mark.parametrize("scenario", ["test", "E1-3", "lab"])
def test_the_oracle_picks_the_brute_force_best_sequence(scenario):
    """The kernel's pruned depth-first search against every sequence simulated on its own, on
    worlds driven to many states (near walls, near discs, at the goal's edge)."""
    config = resolve_config({}, {})
    env = batched_env(scenario, 64, eval_env_config(config), [config.reward], [3])
    oracle, rng = Oracle(config.env), np.random.default_rng(0)
    obs, _ = env.reset()
    for step in range(12):
        action = oracle(obs, env)
        if step % 3 == 2:
            np.testing.assert_array_equal(action, _brute_force_oracle(oracle, env))
        wander = rng.random(len(action)) < 0.4
        obs, *_ = env.step(np.where(wander, rng.integers(0, 10, len(action)), action))


def test_the_oracle_reads_polygons_and_walls():
    """A wall piece and a triangle in the way: the kernel sees them as the brute force does."""
    arena = {**OPEN, "static": [
        {"type": "polygon", "points": [[1.0, 0.2], [1.6, 0.9], [1.0, 1.2]]},
        {"type": "wall", "points": [[2.0, 0.6], [2.0, 1.9]]},
    ]}  # fmt: skip
    config = resolve_config({}, {})
    env = batched_env(parse_scenario(arena), 64, eval_env_config(config), [config.reward], [5])
    oracle = Oracle(config.env)
    obs, _ = env.reset()
    for _ in range(4):
        action = oracle(obs, env)
        np.testing.assert_array_equal(action, _brute_force_oracle(oracle, env))
        obs, *_ = env.step(action)
