"""The map's moving returns (nav/moving.py, nav/occupancy.py): a walker is mapped where it is
and leaves no trail; walls stay."""

from __future__ import annotations

import numpy as np

import sim
from agent.config import TrainConfig
from agent.evaluate import eval_env_config
from nav import GridGraph, MapNavigator, NavConfig, OccupancyMap
from nav.moving import LAG, MovingReturns
from sim.lidar import beam_angles
from sim.scenario import parse_scenario

# a 3 x 2 m room, a box in a corner, one walker crossing the room at x = 1.5
WALKER = {
    "name": "walker",
    "arena": {"width": 3.0, "height": 2.0},
    "start": [0.4, 1.0],
    "goal": [2.6, 1.0],
    "static": [{"type": "rect", "min": [2.3, 1.5], "max": [2.7, 1.8]}],
    "moving": [
        {"type": "patrol", "radius": 0.12, "speed": [0.06, 0.06],
         "waypoints": [[1.5, 0.3], [1.5, 1.7]]}
    ],
}


def test_a_moving_return_is_mapped_for_its_scan_alone_and_its_cell_stays_dynamic():
    graph = GridGraph((20, 20), 0.1)
    grid = OccupancyMap(1, graph, np.array([0.0, np.pi / 2]), 3.5, clear_range=0.0)
    pose, world = np.array([[0.05, 0.05, 0.0]]), np.array([0])
    wall, walker = graph.cells(0.05, 1.55), graph.cells(1.05, 0.05)

    def scan(r_walker, moving):
        return grid.update(world, pose, np.array([[r_walker, 1.5]]), np.array([[moving, False]]))

    pos, new = scan(1.0, True)  # the walker at x = 1.05 and the wall at y = 1.55
    assert set(new.tolist()) == {int(walker), int(wall)}
    assert grid.occupied[0, walker] and grid.score[0, walker] == 0 and grid.dynamic[0, walker]
    assert grid.score[0, wall] > 0 and not grid.dynamic[0, wall]
    pos, new = scan(1.0, True)  # still there: occupied, but not newly
    assert grid.occupied[0, walker] and len(new) == 0
    pos, new = scan(0.6, True)  # it moved on: its old cell is free at once
    later = graph.cells(0.65, 0.05)
    assert not grid.occupied[0, walker] and grid.occupied[0, later]
    assert new.tolist() == [int(later)]
    pos, new = scan(1.0, False)  # a return in a dynamic cell counts as moving, flagged or not
    assert grid.transient[0, walker] and grid.score[0, walker] == 0
    scan(np.inf, False)
    assert not grid.occupied[0, walker] and not grid.occupied[0, later]
    assert grid.occupied[0, wall]  # the wall's evidence stays: it is seen every scan


def walker_run(moving_range: float, steps: int = 80):
    """A robot turning where it stands while the walker walks by 1.1 m away; the navigator
    after ``steps``. Its beams clear no farther than 0.6 m: where few beams pass again (a
    sparse scan, a walker far off or behind another), a trail stays."""
    config = TrainConfig()
    env_config = eval_env_config(config)
    env = sim.BatchedNavEnv(parse_scenario(WALKER), num_envs=4, config=env_config, seed=3)
    env.reset()
    cfg, sc = env.config, env.scenario
    nav = MapNavigator(
        NavConfig(planner="map", moving_range=moving_range, clear_range=0.6), 4,
        (0.0, 0.0, sc.width, sc.height), sc.goal, beam_angles(cfg.lidar.n_beams),
        cfg.lidar.range_max, cfg.robot.radius, track_angles=beam_angles(360),
    )
    turn = len(cfg.action_table())  # the shield's turn in place: the robot stays where it is
    for _ in range(steps):
        nav.update(env.robot_pose, env.ranges, env.episode_steps == 0,
                   lambda rows: env.worlds.dense_scan(rows, 360))
        env.step(np.full(4, turn))
    return env, nav


def trail_cells(env, nav) -> np.ndarray:
    """(N,) occupied cells of each map 0.25 m or more from the walker and from every wall and
    box: a trail."""
    x, y = nav.graph.centres(np.arange(nav.graph.size))
    walker = env.obstacle_positions[:, 0]
    far = np.hypot(x[None] - walker[:, 0:1], y[None] - walker[:, 1:2]) > 0.25
    box = (x > 2.3 - 0.25) & (x < 2.7 + 0.25) & (y > 1.5 - 0.25)
    inside = (x > 0.25) & (x < 2.75) & (y > 0.25) & (y < 1.75) & ~box
    return (nav.map.occupied & far & inside[None]).sum(axis=1)


def test_the_walkers_trail_is_left_out_of_the_map_and_the_box_is_kept():
    env, tracked = walker_run(1.5)
    _, untracked = walker_run(0.0)
    assert (trail_cells(env, untracked) >= 10).all()  # untracked, the walker leaves a trail
    assert (trail_cells(env, tracked) <= 4).all()  # the few returns not seen moving
    x, y = tracked.graph.centres(np.arange(tracked.graph.size))
    rim = (x > 2.2) & (x < 2.8) & (y > 1.4) & (y < 1.9)
    assert (tracked.map.occupied[:, rim].sum(axis=1) >= 3).all()  # the box's near side


def test_moving_returns_are_the_walkers_and_hardly_ever_a_walls():
    config = TrainConfig()
    env = sim.BatchedNavEnv(parse_scenario(WALKER), num_envs=8, config=eval_env_config(config),
                            seed=5)
    env.reset()
    angles = beam_angles(360)
    moving = MovingReturns(8, angles, env.config.lidar.range_max, reach=1.5)
    turn, rows = len(env.config.action_table()), np.arange(8)
    hits = np.zeros((2, 2))  # truth (wall, walker) x flagged (no, yes), returns within reach
    for step in range(40):
        pose, ranges = env.robot_pose, env.worlds.dense_scan(rows, 360)
        flags = moving.flags(rows, pose, ranges)
        if step >= LAG:
            a = pose[:, 2:3] + angles
            hx, hy = pose[:, 0:1] + ranges * np.cos(a), pose[:, 1:2] + ranges * np.sin(a)
            walker = env.obstacle_positions[:, 0]
            on = np.hypot(hx - walker[:, 0:1], hy - walker[:, 1:2]) < 0.12 + 0.04
            near = ranges < 1.5
            for t in (0, 1):
                for f in (0, 1):
                    hits[t, f] += ((on == t) & (flags == f) & near).sum()
        env.step(np.full(8, turn))
    recall = hits[1, 1] / hits[1].sum()
    false_alarms = hits[0, 1] / hits[0].sum()
    assert hits[1].sum() > 500 and recall > 0.6 and false_alarms < 0.01
