"""Foresight: scan points' motion from two scans (static scenes, a disc by hand) and the shield
checking its arcs against where the points will be."""

from __future__ import annotations

import numpy as np
import pytest

from agent.shield import SHIELD_MARGIN, ArcCheck, Shield, shielded
from nav.scan_motion import WINDOW, ScanMotion, _median, window_edge
from sim import BatchedNavEnv, lidar
from sim.config import EnvConfig
from sim.lidar import beam_angles
from sim.scenario import parse_scenario

CONFIG = EnvConfig()
DENSE = beam_angles(360)
RANGE_MAX = CONFIG.lidar.range_max


def static_motion(scenario, worlds: int, steps: int) -> tuple[np.ndarray, int]:
    """Random drives (turns in place too) in a static scenario with the LDS-01's range noise:
    the fastest point velocity (m/s) of every world-step with a previous scan, and the points
    tracked."""
    config = CONFIG.model_copy(
        update={"lidar": CONFIG.lidar.model_copy(update={"noise_std": 0.01})}
    )
    env = BatchedNavEnv(scenario, num_envs=worlds, config=config, seed=4)
    env.reset()
    motion = ScanMotion(worlds, DENSE, RANGE_MAX, CONFIG.dt)
    rng = np.random.default_rng(0)
    rows, fastest, tracked = np.arange(worlds), [], 0
    for _ in range(steps):
        scan = env.worlds.dense_scan(rows, 360)
        had = motion.valid.copy()
        velocity = motion.update(rows, env.robot_pose, scan)
        fastest.append(np.hypot(velocity[..., 0], velocity[..., 1]).max(-1)[had])
        tracked += (scan < 0.8).sum()
        _, _, terminated, truncated, _ = env.step(rng.integers(0, len(CONFIG.step_table()), worlds))
        motion.forget(np.flatnonzero(terminated | truncated))  # a new episode: a new place
    return np.concatenate(fastest), tracked


def test_nothing_moves_in_a_walled_room_while_the_robot_drives_and_turns():
    room = parse_scenario({"arena": {"width": 1.6, "height": 1.2}, "start": [0.8, 0.6],
                           "goal": [1.3, 0.6], "static": []})
    fastest, tracked = static_motion(room, 64, 12)
    assert len(fastest) > 500 and tracked > 10_000  # near walls: points were tracked
    assert not fastest.any()


def test_static_mazes_show_motion_rarely_and_slowly():
    # corners and short faces (a door's jamb) change as the robot moves past them: measured
    # 0.3-0.5 % of world-steps with a segment moving, at most 0.08 m/s
    for name in ("E2-2", "E1-3"):
        fastest, _ = static_motion(name, 128, 16)
        assert len(fastest) > 1000
        assert (fastest > 0).mean() < 0.01 and fastest.max() < 0.15, name


def disc_scan(robot: tuple[float, float, float], disc: tuple[float, float]) -> np.ndarray:
    """(1, 360) ranges from ``robot`` (x, y, heading) of a 0.12 m disc at ``disc``, no walls."""
    return lidar.scan(
        np.array([robot[:2]]), np.array([robot[2]]), 360, None,
        np.array([[disc]]), np.array([0.12]), RANGE_MAX,
    ).astype(np.float64)  # fmt: skip


def test_a_disc_coming_at_the_robot_is_seen_at_its_speed_in_the_robots_frame():
    # the disc moves 0.04 m per 0.5 s straight at the robot (0.08 m/s, world frame -x) while the
    # robot turns in place by 0.75 rad: in the robot's new frame the velocity is the world's
    # (-0.08, 0) rotated by -0.75 rad
    motion = ScanMotion(1, DENSE, RANGE_MAX, CONFIG.dt)
    first = disc_scan((1.0, 1.0, 0.0), (1.6, 1.0))
    assert not motion.update(np.array([0]), np.array([[1.0, 1.0, 0.0]]), first).any()
    second = disc_scan((1.0, 1.0, 0.75), (1.56, 1.0))
    velocity = motion.update(np.array([0]), np.array([[1.0, 1.0, 0.75]]), second)[0]
    seen = second[0] < RANGE_MAX
    assert seen.sum() >= 20
    assert (velocity[seen] == velocity[seen][0]).all()  # one object, one velocity
    expected = np.array([-np.cos(0.75), np.sin(0.75)])  # the direction
    speed = np.hypot(*velocity[seen][0])
    assert velocity[seen][0] @ expected / speed > np.cos(np.radians(3))
    # nearest points see the motion along the surface normals: a point of the visible arc at
    # angle phi off the line of sight moves by 0.04 cos(phi); the median lies a little short
    assert 0.8 * 0.08 < speed <= 0.08
    assert not velocity[~seen].any()


def test_a_new_episode_or_a_gap_in_the_scans_gives_no_velocity():
    motion = ScanMotion(2, DENSE, RANGE_MAX, CONFIG.dt)
    pose = np.array([[1.0, 1.0, 0.0]] * 2)
    motion.update(np.arange(2), pose, np.vstack([disc_scan((1, 1, 0), (1.6, 1.0))] * 2))
    motion.forget(np.array([1]))
    velocity = motion.update(np.arange(2), pose, np.vstack([disc_scan((1, 1, 0), (1.56, 1.0))] * 2))
    assert velocity[0].any() and not velocity[1].any()
    motion.keep(np.array([1]))  # world 1 alone goes on, with its own memory
    assert motion.valid.tolist() == [True] and motion.prev_x.shape == (1, 360)


def test_an_arc_is_checked_against_where_a_moving_point_will_be_by_hand():
    arcs = ArcCheck(CONFIG, horizon=1.0, samples=4)
    slow = np.array([2])  # (0.11, 0): samples 0.0275, 0.055, 0.0825, 0.11 m ahead
    assert CONFIG.action_table()[2] == (0.11, 0.0)
    ranges = np.full((1, 360), RANGE_MAX)
    ranges[0, 0] = 0.5  # one point straight ahead
    still = arcs.scan_clearance(ranges, DENSE, slow)
    coming = arcs.scan_clearance(ranges, DENSE, slow, velocity=np.zeros((1, 360, 2)) + [-0.1, 0])
    radius = CONFIG.robot.radius
    assert still[0] == pytest.approx(0.5 - 0.11 - radius)
    assert coming[0] == pytest.approx(0.5 - 0.1 - 0.11 - radius)  # 0.1 m closer after 1 s
    zero = arcs.scan_clearance(ranges, DENSE, velocity=np.zeros((1, 360, 2)))
    np.testing.assert_array_equal(zero, arcs.scan_clearance(ranges, DENSE))
    # standing still for half the hold (2 of 4 samples: 0.5 s) against the same point
    assert arcs.stay_clearance(ranges, DENSE, np.zeros((1, 360, 2)) + [-0.1, 0], 2)[0] == (
        pytest.approx(0.5 - 0.05 - radius)
    )


def boxed_in_with_a_point_coming(speed: float) -> tuple[np.ndarray, np.ndarray]:
    """Ranges (1, 360) of a wall 3 cm ahead of the robot's disc (every arc blocked) and a point
    0.2 m to its left, and velocities moving that point at ``speed`` toward the robot."""
    ranges = np.full((1, 360), RANGE_MAX)
    ahead = np.abs(DENSE) < np.radians(75)
    ranges[0, ahead] = (CONFIG.robot.radius + 0.03) / np.cos(DENSE[ahead])
    left = int(np.argmin(np.abs(DENSE - np.pi / 2)))
    ranges[0, left] = 0.2
    velocity = np.zeros((1, 360, 2))
    velocity[0, left] = [0.0, -speed]
    return ranges, velocity


def test_boxed_in_with_something_coming_the_shield_leaves_rather_than_turning():
    arcs = ArcCheck(CONFIG, horizon=1.0, samples=4)
    scores = np.zeros((1, len(CONFIG.action_table())))
    scores[0, 7] = 1.0  # the policy wants straight ahead, into the wall
    ranges, coming = boxed_in_with_a_point_coming(0.25)
    assert (arcs.scan_clearance(ranges, DENSE, points=2) <= SHIELD_MARGIN).all()  # boxed in
    turn = arcs.turn(scores, ranges, DENSE)[0]
    assert shielded(arcs, scores, ranges, DENSE)[0] == turn  # blind to motion: it turns
    # the point reaches a robot that stays: 0.2 - 0.25 x 0.5 - radius < the margin
    stay = arcs.stay_clearance(ranges, DENSE, coming, 2)[0]
    assert stay == pytest.approx(0.2 - 0.125 - CONFIG.robot.radius)
    brief = arcs.scan_clearance(ranges, DENSE, points=2, velocity=coming)[0]
    assert brief.max() > stay
    # backing up 0.11 m/s for 0.5 s: 0.055 m back when the point is 0.2 - 0.125 m to the left
    back = arcs.backup_clearance(ranges, DENSE, coming, 2)[0]
    assert back == pytest.approx(np.hypot(0.055, 0.075) - CONFIG.robot.radius)
    assert back > brief.max() and shielded(arcs, scores, ranges, DENSE, coming)[0] == arcs.backup
    assert CONFIG.step_table()[arcs.backup] == (-0.11, 0.0)
    # a wall 2.5 cm behind too: of the actions, the one that stays clearest
    behind = int(np.argmin(np.abs(np.abs(DENSE) - np.pi)))
    ranges[0, behind] = CONFIG.robot.radius + 0.025
    assert arcs.backup_clearance(ranges, DENSE, coming, 2)[0] < brief.max()
    assert shielded(arcs, scores, ranges, DENSE, coming)[0] == brief.argmax() != turn
    # a slow point that does not reach it within the half hold: it turns, as before
    ranges, slow = boxed_in_with_a_point_coming(0.02)
    assert shielded(arcs, scores, ranges, DENSE, slow)[0] == turn


def test_the_simulators_shield_sees_a_disc_coming_only_with_foresight():
    # a disc rolling at 0.1 m/s straight at a robot that turns in place: after 1 s its centre is
    # 0.52 m ahead, and the fast straight arc (0.22 m in 1 s) keeps 0.52 - 0.22 - 0.225 = 0.075 m
    # from where the disc is, but 0.1 m less from where it will be: -0.025 m
    scenario = parse_scenario({
        "arena": {"width": 4.0, "height": 2.0}, "start": [1.0, 1.0], "start_heading": 0.0,
        "goal": [3.5, 1.0], "static": [],
        "moving": [{"type": "patrol", "radius": 0.12, "speed": [0.1, 0.1],
                    "waypoints": [[1.62, 1.0], [0.3, 1.0]], "phase": [0.0, 0.0]}],
    })  # fmt: skip
    env = BatchedNavEnv(scenario, 1, CONFIG.model_copy(update={"random_start": False}))
    obs, _ = env.reset(seed=0)
    q = np.zeros((1, len(CONFIG.action_table())))
    q[0, 7] = 1.0  # (0.22, 0)
    blind = Shield(CONFIG, 1.0, beams=360, foresight=False)
    seeing = Shield(CONFIG, 1.0, beams=360, foresight=True)
    turns = len(CONFIG.action_table()) + np.array([0, 1])  # right, then back left
    for turn in turns:
        seeing.choose(q, obs, env)  # the shield sees every scan
        obs, *_ = env.step(turn[None])
    assert env.obstacle_positions[0, 0, 0] == pytest.approx(1.52)
    np.testing.assert_allclose(env.robot_pose[0], [1.0, 1.0, 0.0], atol=1e-12)
    assert blind.choose(q, obs, env)[0] == 7
    assert seeing.choose(q, obs, env)[0] != 7


def test_a_scanner_short_of_a_full_turn_does_not_join_its_two_ends():
    # 270 degrees (a hokuyo's field of view): samples 0-99 close in by 3 cm, samples 171-270,
    # at the other end and 3 cm farther, stand still; joined across the blind sector they would
    # be one segment whose median does not move
    angles = np.radians(np.linspace(-135, 135, 271))
    motion = ScanMotion(1, angles, RANGE_MAX, CONFIG.dt)
    assert not motion.closed and ScanMotion(1, DENSE, RANGE_MAX, CONFIG.dt).closed
    before = np.full(271, 0.40)
    before[100:171] = 1.0
    after = before.copy()
    after[:100] = 0.37
    origin = np.zeros((1, 3))
    motion.update(np.array([0]), origin, before[None])
    velocity = motion.update(np.array([0]), origin, after[None])[0]
    radial = (velocity[:100] * np.stack([np.cos(angles[:100]), np.sin(angles[:100])], 1)).sum(1)
    assert np.all(radial < -0.03) and not velocity[100:].any()  # about 0.06 m/s inward


def test_in_a_corridor_the_shield_backs_away_from_a_disc_coming_head_on():
    # a corridor 0.34 m wide, a disc of 0.12 m rolling down it at 0.08 m/s toward a robot whose
    # policy only wants to go ahead: the blind shield turns in place there and is hit; with
    # foresight, once the disc would reach a robot that stays, the shield backs away from it
    walls = [{"type": "rect", "min": [0.0, 0.0], "max": [3.0, 0.83]},
             {"type": "rect", "min": [0.0, 1.17], "max": [3.0, 2.0]}]
    scenario = parse_scenario({
        "arena": {"width": 3.0, "height": 2.0}, "start": [1.0, 1.0], "start_heading": 0.0,
        "goal": [2.8, 1.0], "static": walls,
        "moving": [{"type": "patrol", "radius": 0.12, "speed": [0.08, 0.08],
                    "waypoints": [[2.5, 1.0], [0.3, 1.0]], "phase": [0.0, 0.0]}],
    })  # fmt: skip
    q = np.zeros((1, len(CONFIG.action_table())))
    q[0, 7], q[0, 2] = 1.0, 0.5  # (0.22, 0), then (0.11, 0)
    n = len(CONFIG.action_table())

    def drive(foresight: bool) -> tuple[list[int], list[float], bool]:
        """The shield's actions, the gap to the disc before each, and whether it was hit."""
        env = BatchedNavEnv(scenario, 1, CONFIG.model_copy(update={"random_start": False}))
        obs, _ = env.reset(seed=0)
        shield = Shield(CONFIG, 1.25, beams=360, foresight=foresight)
        taken, gaps = [], []
        for _ in range(20):
            gap = np.hypot(*(env.obstacle_positions[0, 0] - env.robot_pose[0, :2]))
            gaps.append(gap - 0.12 - CONFIG.robot.radius)
            taken.append(int(shield.choose(q, obs, env)[0]))
            obs, _, terminated, _, info = env.step(np.array(taken[-1:]))
            if terminated[0]:
                return taken, gaps, bool(info["collision"][0])
        return taken, gaps, False

    taken, _, hit = drive(foresight=False)
    assert hit and n + 2 not in taken and {n, n + 1} & set(taken)  # turned in place, and hit
    taken, gaps, _ = drive(foresight=True)
    first = taken.index(n + 2)  # the back-up (0.11 m/s straight back: faster than the disc)
    assert set(taken[:first]) <= {2, 7} and gaps[first] < 0.1  # ahead until the disc is close
    assert taken[first + 1] == n + 2 and gaps[first + 2] > gaps[first + 1] > gaps[first]


def brute_force_velocities(prev: np.ndarray, pose: np.ndarray, ranges: np.ndarray,
                           angles: np.ndarray, closed: bool, track_range: float) -> np.ndarray:
    """The tracker's velocities (P, 2) by the letter of nav/scan_motion.py: every tracked
    point's nearest previous point (``prev`` (P, 2), NaN: none) within MAX_SHIFT among all of
    them, segments split at range steps, each segment's median displacement."""
    from nav.scan_motion import MAX_SHIFT, MIN_POINTS, MIN_SHIFT, SEGMENT_JUMP

    p, hit = len(ranges), ranges < RANGE_MAX * 0.999
    c, s = np.cos(pose[2]), np.sin(pose[2])
    pts = pose[:2] + ranges[:, None] * np.stack([np.cos(angles + pose[2]),
                                                 np.sin(angles + pose[2])], axis=1)
    shift = np.full((p, 2), np.nan)
    for j in np.flatnonzero(ranges < track_range):
        d2 = ((pts[j] - prev) ** 2).sum(axis=1)
        if np.nanmin(d2) < MAX_SHIFT**2:
            shift[j] = pts[j] - prev[np.nanargmin(d2)]
    breaks = ~hit | (np.abs(ranges - np.roll(ranges, 1)) > SEGMENT_JUMP)
    if not closed:
        breaks[0] = True
    out, start = np.zeros((p, 2)), int(np.argmax(breaks)) if breaks.any() else 0
    order = np.roll(np.arange(p), -start)
    segment = np.cumsum(breaks[order])
    for label in np.unique(segment):
        members = order[(segment == label) & hit[order]]
        moved = shift[members][~np.isnan(shift[members, 0])]
        if len(members) and len(moved) >= MIN_POINTS:
            mx, my = np.median(moved, axis=0)
            if MIN_SHIFT <= np.hypot(mx, my) <= MAX_SHIFT:
                out[members] = [(c * mx + s * my) / CONFIG.dt, (c * my - s * mx) / CONFIG.dt]
    return out


@pytest.mark.parametrize("full_turn", [True, False])
def test_the_tracker_matches_a_brute_force_nearest_point_search(full_turn):
    """Random drives and turns through `train` (walls, boxes, seven walkers) with range noise,
    over a full turn and a 270-degree scanner: the velocities equal the brute force's."""
    samples = np.arange(360) if full_turn else np.arange(-135, 136) % 360
    angles = DENSE if full_turn else np.radians(np.arange(-135, 136))
    config = CONFIG.model_copy(
        update={"lidar": CONFIG.lidar.model_copy(update={"noise_std": 0.01})}
    )
    env = BatchedNavEnv("train", num_envs=6, config=config, seed=2)
    env.reset()
    motion = ScanMotion(6, angles, RANGE_MAX, CONFIG.dt, track_range=1.5)
    rng, rows, prev, checked = np.random.default_rng(3), np.arange(6), None, 0
    for _ in range(25):
        pose = env.robot_pose.copy()
        ranges = env.worlds.dense_scan(rows, 360)[:, samples]
        velocity = motion.update(rows, pose, ranges)
        if prev is not None:
            for w in rows:
                ref = brute_force_velocities(prev[w], pose[w], ranges[w], angles,
                                             motion.closed, 1.5)  # fmt: skip
                np.testing.assert_allclose(velocity[w], ref, rtol=0, atol=1e-12)
                checked += int((ref != 0).any(axis=1).sum())
        prev = np.stack([motion.prev_x, motion.prev_y], axis=2).copy()
        env.step(rng.integers(0, 10, 6))
    assert checked > 50  # moving points among them


def circle_ranges(pose: np.ndarray, angles: np.ndarray, centres: np.ndarray,
                  radii: np.ndarray) -> np.ndarray:
    """Ranges (P,) of the rays at ``angles`` from ``pose`` (x, y, yaw) to the nearest circle
    (from inside one, its far side); inf where none within RANGE_MAX."""
    d = np.stack([np.cos(angles + pose[2]), np.sin(angles + pose[2])], axis=1)
    o = centres - pose[:2]
    b = d @ o.T
    disc = b**2 - ((o**2).sum(axis=1) - radii**2)
    root = np.sqrt(np.maximum(disc, 0.0))
    t = np.where(b - root > 0, b - root, b + root)
    r = np.where((disc >= 0) & (t > 0), t, np.inf).min(axis=1)
    return np.where(r < RANGE_MAX, r, np.inf)


def test_the_tracker_matches_a_brute_force_search_on_rays_that_do_not_divide_a_turn():
    """500 samples over 229 degrees (a turn is 783.8 of their steps, so the blind sector's last
    step is short): a round room, posts and walkers drawn at random, the robot driving and
    turning between the two scans; the velocities equal the brute force's."""
    angles = np.linspace(-2.0, 2.0, 500)
    rng, checked, moving = np.random.default_rng(8), 0, 0
    motion = ScanMotion(1, angles, RANGE_MAX, CONFIG.dt, track_range=1.5)
    assert not motion.closed
    for _ in range(300):
        centres = np.vstack([[0.0, 0.0], rng.uniform(-0.9, 0.9, (6, 2))])
        radii = np.r_[1.3, rng.uniform(0.05, 0.2, 6)]
        pose = np.r_[rng.uniform(-0.4, 0.4, 2), rng.uniform(-np.pi, np.pi)]
        before = circle_ranges(pose, angles, centres, radii)
        step = rng.uniform(-0.08, 0.08, (7, 2)) * (rng.random((7, 1)) < 0.5)
        step[0] = 0.0  # the room stands still
        after_pose = pose + np.r_[rng.uniform(-0.1, 0.1, 2), rng.uniform(-0.4, 0.4)]
        after = circle_ranges(after_pose, angles, centres + step, radii)
        after = after + rng.normal(0, 0.004, after.shape)
        motion.forget(np.array([0]))
        motion.update(np.array([0]), pose[None], before[None])
        prev = np.stack([motion.prev_x[0], motion.prev_y[0]], axis=1).copy()
        velocity = motion.update(np.array([0]), after_pose[None], after[None])[0]
        ref = brute_force_velocities(prev, after_pose, after, angles, False, 1.5)
        np.testing.assert_allclose(velocity, ref, rtol=0, atol=1e-12)
        checked += int(np.isfinite(after).sum())
        moving += int((ref != 0).any(axis=1).sum())
    assert checked > 50_000 and moving > 1_000


@pytest.mark.parametrize("angles", [
    DENSE,  # a full turn
    np.radians(np.linspace(-135, 135, 271)),  # 270 degrees, 1 degree apart: divides the turn
    np.linspace(-2.0, 2.0, 500),  # a turn is 783.8 steps: the blind sector's last step is short
    np.linspace(-2.086, 2.086, 681),  # the Hokuyo bag's layout
])
def test_no_ray_outside_a_points_window_is_nearer_than_the_window_edge(angles):
    """Brute force over random bearings: every ray more than WINDOW rays (round the turn) from
    the bearing's nearest ray lies at least window_edge from it."""
    motion = ScanMotion(1, angles, RANGE_MAX, CONFIG.dt)
    step = motion.step
    circle = len(angles) if motion.closed else int(np.ceil(2 * np.pi / step - 1e-9))
    rays = angles[0] + step * np.arange(circle)
    edge = window_edge(step, circle, WINDOW)
    assert edge > 0
    bearing = np.random.default_rng(9).uniform(-np.pi, np.pi, 20_000)
    off = np.abs(np.angle(np.exp(1j * (bearing[:, None] - rays[None]))))  # (B, circle)
    nearest = off.argmin(axis=1)
    apart = np.abs((np.arange(circle)[None] - nearest[:, None] + circle // 2) % circle
                   - circle // 2)  # rays between, round the turn
    outside = np.where(apart > WINDOW, off, np.inf).min(axis=1)
    assert (outside >= edge).all() and outside.min() < edge + 0.6 * step  # a bound, and tight


def test_the_median_by_selection_equals_numpys_with_ties_and_equal_values():
    rng = np.random.default_rng(5)
    cases = [np.zeros(7), np.ones(8), np.array([2.0]), np.array([3.0, -1.0])]
    for n in range(1, 90):
        cases += [rng.normal(size=n), rng.integers(-2, 3, n).astype(float)]
        cases.append(np.sort(rng.normal(size=n))[::-1].copy())  # descending: a bad pivot order
    for a in cases:
        work = a.copy()
        assert _median(work, len(a)) == np.median(a)
        np.testing.assert_array_equal(np.sort(work), np.sort(a))  # reordered, nothing lost

