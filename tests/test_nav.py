"""The navigator: occupancy against a brute-force ray marcher, grid paths against a plain Dijkstra,
rerouting when a passage turns out closed, mazes solved, SPL hand cases, nav.* keys validated."""

from __future__ import annotations

import heapq

import numpy as np
import pytest
from doe_cli import run

import sim
from agent.baselines import DWA
from agent.config import TrainConfig, resolve_config
from agent.evaluate import eval_env_config, run_episodes, spl
from nav import (
    GridGraph,
    MapNavigator,
    NavConfig,
    Navigator,
    OccupancyMap,
    shortest_path_length,
    square_extent,
)
from nav.occupancy import MAX_SCORE, MISS
from navdoe.errors import InputError
from sim.scenario import parse_scenario

OPEN = {
    "name": "open",
    "arena": {"width": 3.0, "height": 2.0},
    "start": [0.4, 1.0],
    "goal": [2.6, 1.0],
    "static": [],
    "moving": [],
}


KING_MOVES = [(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
KNIGHT_MOVES = [(a * p, b * q) for a, b in ((1, 2), (2, 1)) for p in (-1, 1) for q in (-1, 1)]


def dijkstra_reference(cost: np.ndarray, goal: int, shape: tuple[int, int], cell: float,
                       moves=KING_MOVES):
    """Textbook Dijkstra with a heap over the grid's moves: edge = length x mean cost."""
    h, w = shape
    dist = np.full(h * w, np.inf)
    dist[goal] = 0.0
    heap = [(0.0, goal)]
    while heap:
        d, u = heapq.heappop(heap)
        if d > dist[u]:
            continue
        i, j = divmod(u, w)
        for di, dj in moves:
            if 0 <= i + di < h and 0 <= j + dj < w:
                v = (i + di) * w + j + dj
                nd = d + cell * np.hypot(di, dj) * 0.5 * (cost[u] + cost[v])
                if nd < dist[v]:
                    dist[v] = nd
                    heapq.heappush(heap, (nd, v))
    return dist


def test_grid_paths_match_a_plain_dijkstra_on_random_grids():
    rng = np.random.default_rng(0)
    shape, cell = (9, 13), 0.1
    graph = GridGraph(shape, cell)
    cost = rng.uniform(1.0, 3.0, (3, graph.size))
    cost[rng.random(cost.shape) < 0.25] = np.inf  # walls
    goals = rng.integers(0, graph.size, 3)
    cost[np.arange(3), goals] = 1.0
    dist, nxt = graph.search(cost, goals)
    for k in range(3):
        np.testing.assert_allclose(dist[k], dijkstra_reference(cost[k], goals[k], shape, cell))
        # following the next cells from anywhere reachable ends at the goal
        reachable = np.flatnonzero(np.isfinite(dist[k]))
        path = graph.trace(nxt[k : k + 1].repeat(len(reachable), 0), reachable, graph.size)
        assert (path[:, -1] == goals[k]).all()


@pytest.mark.parametrize("neighbours", [8, 16])
def test_a_star_toward_a_target_finds_the_plain_dijkstra_cost_and_path(neighbours):
    rng = np.random.default_rng(1)
    shape, cell = (12, 17), 0.1
    graph = GridGraph(shape, cell, neighbours)
    moves = KING_MOVES + (KNIGHT_MOVES if neighbours == 16 else [])
    cost = rng.uniform(1.0, 3.0, (4, graph.size))
    cost[rng.random(cost.shape) < 0.2] = np.inf
    goals, targets = rng.integers(0, graph.size, 4), rng.integers(0, graph.size, 4)
    cost[np.arange(4), goals] = cost[np.arange(4), targets] = 1.0
    dist, nxt = graph.search(cost, goals, targets=targets)
    for k in range(4):
        reference = dijkstra_reference(cost[k], goals[k], shape, cell, moves)
        assert dist[k, targets[k]] == pytest.approx(reference[targets[k]])
        if np.isfinite(reference[targets[k]]):  # the traced path costs what the search says
            path = graph.trace(nxt[k : k + 1], targets[k : k + 1], graph.size)[0]
            i, j = np.divmod(path, shape[1])
            steps = cell * np.hypot(np.diff(i), np.diff(j)) * 0.5 * (
                cost[k, path[1:]] + cost[k, path[:-1]]
            )
            assert path[-1] == goals[k] and steps.sum() == pytest.approx(reference[targets[k]])


def test_near_distance_matches_a_brute_force_nearest_occupied_cell():
    rng = np.random.default_rng(2)
    graph = GridGraph((10, 14), 0.1)
    occupied = rng.random((3, graph.size)) < 0.05
    got = graph.near_distance(occupied, 0.35)
    x, y = graph.centres(np.arange(graph.size))
    for k in range(3):
        ox, oy = x[occupied[k]], y[occupied[k]]
        d = np.hypot(x[:, None] - ox, y[:, None] - oy).min(axis=1)
        np.testing.assert_allclose(got[k], np.where(d < 0.35, d, np.inf), atol=1e-12)


def brute_force_cells(x, y, angle, reach, cell, shape):
    """Chord (m) of one ray from (x, y) over [0, reach) in every cell, marched at 0.1 mm."""
    chord = np.zeros(shape[0] * shape[1])
    t = np.arange(0.0, reach, 1e-4)
    px, py = x + t * np.cos(angle), y + t * np.sin(angle)
    inside = (px >= 0) & (py >= 0) & (px < shape[1] * cell) & (py < shape[0] * cell)
    cells = (py[inside] // cell).astype(int) * shape[1] + (px[inside] // cell).astype(int)
    np.add.at(chord, cells, 1e-4)
    return chord


def test_occupancy_of_a_known_scan_matches_a_brute_force_ray_marcher():
    cell, shape, range_max, clear_range = 0.05, (40, 60), 3.5, 1.2
    graph = GridGraph(shape, cell)
    beams = np.arange(8) * (2 * np.pi / 8)
    ranges = np.array([0.7, 3.5, 1.9, 0.33, 3.5, 1.0, 2.4, 0.52])
    pose = np.array([[1.31, 0.97, 0.4]])
    grid = OccupancyMap(1, graph, beams, range_max, clear_range)
    grid.score[:] = MISS  # everything seen occupied once: the scan clears what it passes through
    pos, new = grid.update(np.array([0]), pose, ranges[None])
    x, y, th = pose[0]
    hits = {
        int(graph.cells(x + r * np.cos(th + b), y + r * np.sin(th + b)))
        for r, b in zip(ranges, beams)
        if r < range_max
        and 0 <= x + r * np.cos(th + b) < 3.0
        and 0 <= y + r * np.sin(th + b) < 2.0
    }
    chords = [
        brute_force_cells(x, y, th + b, min(r - cell if r < range_max else r, clear_range), cell,
                          shape)
        for r, b in zip(ranges, beams)
    ]
    touched, crossed = np.zeros(graph.size, bool), np.zeros(graph.size, bool)
    for c in chords:
        touched |= c > 0
        crossed |= c >= cell + 2e-4  # a chord of one cell holds a sample point for sure
    crossed[list(hits)] = False
    cleared = ~grid.occupied[0]
    assert not (cleared & ~touched).any(), "a cell cleared that no beam passes through"
    assert not (crossed & ~cleared).any(), "a cell a beam crosses left occupied"
    assert all(grid.occupied[0, c] for c in hits)
    assert len(new) == 0 and len(pos) == 0  # every hit cell was occupied already
    grid.clear(np.array([0]))
    pos, new = grid.update(np.array([0]), pose, ranges[None])
    assert set(new.tolist()) == hits and set(np.flatnonzero(grid.occupied[0])) == hits



def test_occupancy_on_a_shifted_grid_from_a_dense_partial_scan_matches_brute_force():
    # a real scanner's layout: 270 samples over 270 degrees, on a grid whose origin is not (0, 0)
    cell, shape, range_max, origin = 0.05, (50, 70), 3.5, (-2.3, 1.7)
    graph = GridGraph(shape, cell, origin=origin)
    beams = np.radians(np.arange(-135.0, 135.0, 1.0))
    rng = np.random.default_rng(3)
    ranges = np.where(rng.random(len(beams)) < 0.2, np.inf, rng.uniform(0.2, 3.0, len(beams)))
    pose = np.array([[-0.6, 2.9, 0.7]])
    grid = OccupancyMap(1, graph, beams, range_max, clear_range=0.0)
    grid.update(np.array([0]), pose, ranges[None])
    x, y, th = pose[0]
    hx, hy = x + ranges * np.cos(th + beams), y + ranges * np.sin(th + beams)
    i, j = np.floor((hy - origin[1]) / cell), np.floor((hx - origin[0]) / cell)
    on = np.isfinite(ranges) & (i >= 0) & (i < shape[0]) & (j >= 0) & (j < shape[1])
    expected = set((i[on] * shape[1] + j[on]).astype(int).tolist())
    assert len(expected) > 100 and set(np.flatnonzero(grid.occupied[0]).tolist()) == expected


def test_square_extent_holds_start_and_goal_with_the_margin():
    x0, y0, x1, y1 = square_extent((1.0, -2.0), (4.0, 0.0), 0.5)
    assert (x0, y0, x1, y1) == pytest.approx((0.5, -3.0, 4.5, 1.0))


def recorded_steps(steps: int):
    """Poses, scans, episode starts and dense scans (360 samples) of 3 worlds of E2-4 (its
    walkers' returns tracked) driven by DWA for ``steps`` steps."""
    config = TrainConfig()
    env = sim.BatchedNavEnv("E2-4", num_envs=3, config=config.env, seed=4)
    obs, _ = env.reset()
    dwa, record = DWA(config.env), []
    for _ in range(steps):
        dense = env.worlds.dense_scan(np.arange(3), 360)
        record.append((env.robot_pose.copy(), env.ranges.copy(), env.episode_steps == 0,
                       lambda rows, dense=dense: dense[rows]))
        obs, *_ = env.step(dwa(obs))
    return env, record


def test_a_restored_navigator_steps_exactly_as_the_one_it_was_saved_from():
    env, record = recorded_steps(50)
    cfg, sc = env.config, env.scenario

    def navigator():
        return MapNavigator(
            NavConfig(planner="map"), 3, (0.0, 0.0, sc.width, sc.height), sc.goal,
            sim.lidar.beam_angles(cfg.lidar.n_beams), cfg.lidar.range_max, cfg.robot.radius,
            track_angles=sim.lidar.beam_angles(360),
        )

    def run(nav, steps):
        return [(nav.update(*step).copy(), nav.map.occupied.copy(),
                 np.stack([getattr(nav.map, k) for k in nav.map.LAYERS])) for step in steps]

    saved = navigator()
    run(saved, record[:30])
    state = saved.get_state()
    ahead = run(saved, record[30:])
    restored, unrestored = navigator(), navigator()
    restored.set_state(state)
    for (w, m, layers), (w2, m2, layers2) in zip(ahead, run(restored, record[30:]), strict=True):
        np.testing.assert_array_equal(w, w2)
        np.testing.assert_array_equal(m, m2)
        np.testing.assert_array_equal(layers, layers2)  # the moving returns' layers too
    assert any(  # without the state the same steps give other maps: the state matters
        not np.array_equal(m, m2)
        for (_, m, _), (_, m2, _) in zip(ahead, run(unrestored, record[30:]), strict=True)
    )

def wall_env(gap_low: bool):
    """An open 3 x 2 m arena whose map gets a wall at x = 1.5 with gaps at y < 0.5, y > 1.5."""
    env = sim.BatchedNavEnv(parse_scenario(OPEN), num_envs=1, seed=0)
    env.reset()
    nav = Navigator(lambda obs, env: np.zeros(len(obs), int), NavConfig(planner="map"), env)
    ys = np.arange(0.5 if gap_low else 0.0, 1.5 if gap_low else 2.0, 0.02)
    return env, nav, ys


def path_y_at_wall(nav) -> float:
    path = nav.path[0]
    return float(path[np.argmin(np.abs(path[:, 0] - 1.5)), 1])


def test_a_passage_discovered_closed_makes_the_planner_reroute():
    env, nav, ys = wall_env(gap_low=True)
    nav.map.score[0, nav.graph.cells(np.full(len(ys), 1.5), ys)] = MAX_SCORE
    nav._plan(np.array([0]), np.array([[1.0, 1.0, 0.0]]))
    assert path_y_at_wall(nav) > 1.5 or path_y_at_wall(nav) < 0.5
    first = path_y_at_wall(nav)
    # the gap it used turns out closed: a scan from the robot's pose sees it
    closing = np.arange(1.5, 2.0, 0.02) if first > 1.5 else np.arange(0.0, 0.5, 0.02)
    cells = nav.graph.cells(np.full(len(closing), 1.5), closing)
    assert nav._on_path(np.zeros(len(cells), int), cells).any()
    nav.map.score[0, cells] = MAX_SCORE
    nav._plan(np.array([0]), np.array([[1.0, 1.0, 0.0]]))
    second = path_y_at_wall(nav)
    assert (second < 0.5) if first > 1.5 else (second > 1.5)
    assert nav.replans[0] == 2


def test_a_periodic_replan_keeps_its_route_unless_another_is_clearly_cheaper():
    env, nav, ys = wall_env(gap_low=True)  # a wall at x = 1.5 from y = 0.5 to 1.5
    nav.map.score[0, nav.graph.cells(np.full(len(ys), 1.5), ys)] = MAX_SCORE
    robot = np.array([[1.0, 1.0, 0.0]])
    nav._plan(np.array([0]), robot)
    first = path_y_at_wall(nav)
    cost = nav._cost(np.array([0]))
    dist, _ = nav.graph.search(cost, [nav.goal_cell])
    start = nav.graph.cells(1.0, 1.0)
    # the route's cost as the search counts it (the first path point is the robot's own cell)
    assert nav._remaining_cost(np.array([0]), cost)[0] == pytest.approx(dist[0, start])
    # the robot steps a cell toward the other gap: that way is now a little cheaper, and the
    # periodic replan keeps the route it has; an urgent one takes the cheaper way
    other = robot + [[0.0, -0.1 if first > 1.5 else 0.1, 0.0]]
    nav._plan(np.array([0]), other, keep_cheap=np.array([True]))
    assert path_y_at_wall(nav) == first and nav.replans[0] == 2
    nav._plan(np.array([0]), other)
    assert (path_y_at_wall(nav) > 1.5) != (first > 1.5)


@pytest.mark.parametrize("scenario", ["E1-2"])
def test_a_maze_the_reactive_planner_cannot_solve_is_solved_with_the_map(scenario):
    config = TrainConfig()
    env_config = eval_env_config(config)
    outcomes = {}
    for planner in ("none", "map"):
        env = sim.BatchedNavEnv(scenario, num_envs=4, config=env_config, seed=1)
        dwa = DWA(env_config)
        policy = dwa if planner == "none" else Navigator(dwa, NavConfig(planner="map"), env)
        outcomes[planner] = run_episodes(policy, env, 4, env_config.max_steps)["outcome"]
    assert (outcomes["none"] != 0).all() and (outcomes["map"] == 0).all()


def test_spl_hand_cases():
    success = np.array([True, True, False, True, True])
    shortest = np.array([2.0, 2.0, 2.0, 3.0, 0.0])
    driven = np.array([2.5, 2.0, 1.0, 2.9, 0.0])  # the 4th drove less than the grid's shortest
    np.testing.assert_allclose(spl(success, shortest, driven), [0.8, 1.0, 0.0, 1.0, 1.0])


def test_shortest_path_is_euclidean_in_the_open_and_goes_around_a_wall():
    radius, goal_radius = 0.105, 0.2
    open_arena = parse_scenario(OPEN)
    x, y = np.array([0.4, 1.0, 2.0]), np.array([1.0, 0.3, 1.7])
    euclid = np.hypot(2.6 - x, 1.0 - y) - goal_radius
    got = shortest_path_length(open_arena, radius, x, y, goal_radius, 0.02)
    np.testing.assert_allclose(got, euclid, rtol=0.03, atol=0.03)
    walled = parse_scenario({**OPEN, "static": [{"type": "rect", "min": [1.4, 0.4],
                                                 "max": [1.6, 2.0]}]})
    # around the wall's lower corner (1.4 - r, 0.4 - r) ... (1.6 + r, 0.4 - r): a disc of
    # radius r keeps r from the corners, so the path bends at (1.4, 0.4 - r) and (1.6, 0.4 - r)
    corner = 0.4 - radius
    around = np.hypot(1.0, 1.0 - corner) + 0.2 + np.hypot(1.0, 1.0 - corner) - goal_radius
    got = shortest_path_length(walled, radius, 0.4, 1.0, goal_radius, 0.02)
    assert around - 0.02 <= got <= 1.03 * around


def test_bad_nav_keys_are_refused_naming_the_key(tmp_path):
    bad = (("nav.planner", "astar"), ("nav.lookahead", "-1"), ("nav.moving_range", "-1"),
           ("nav.foo", "1"))
    for key, value in bad:
        with pytest.raises(InputError, match=key.replace(".", r"\.")):
            resolve_config({}, {key: value})
        code, err = run("train", "studies/smoke.yaml", "--set", f"{key}={value}", "--out",
                        tmp_path / "x")
        assert code == 2 and key in err and len(err.strip().splitlines()) == 1
        assert not (tmp_path / "x").exists()


def test_a_navigated_rollout_is_drawn_with_its_map_and_plan(tmp_path):
    from PIL import Image

    from agent.rollout import navigation_rollout

    config = TrainConfig()
    episode = navigation_rollout(DWA(config.env), config, "E1-2", tmp_path / "nav.png")
    assert episode.outcome == "success"  # DWA alone never leaves E1-2's dead end (test above)
    with Image.open(tmp_path / "nav.png") as image:
        assert image.format == "PNG" and image.size[0] > 300


def test_a_local_planner_with_its_own_lookahead_keeps_it():
    env = sim.BatchedNavEnv("E2-2", num_envs=2, seed=0)
    config = NavConfig(planner="map", lookahead=0.9)
    dwa = DWA(env.config)
    assert Navigator(dwa, config, env).config.lookahead == dwa.lookahead == 0.4
    agent = lambda obs, env: np.zeros(len(obs), dtype=np.intp)  # noqa: E731
    assert Navigator(agent, config, env).config.lookahead == 0.9
