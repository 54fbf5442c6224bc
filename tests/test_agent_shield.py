"""The collision shield: arcs against scan points by hand, and the policy's ranking kept."""

from __future__ import annotations

import numpy as np
import pytest

from agent.shield import DENSE_CHECK, SHIELD_MARGIN, ArcCheck, Shield, best_admissible
from sim import BatchedNavEnv
from sim.config import EnvConfig
from sim.scenario import parse_scenario

CONFIG = EnvConfig()  # actions: (0.11 | 0.22 m/s) x (-1.5, -0.75, 0, 0.75, 1.5 rad/s)
STRAIGHT_SLOW, STRAIGHT_FAST = 2, 7  # indices of (0.11, 0) and (0.22, 0) in the action table


def obs_with_point_ahead(distance: float) -> np.ndarray:
    """An observation whose only scan return is ``distance`` m straight ahead (beam 0)."""
    cfg = CONFIG.lidar
    obs = np.ones((1, cfg.n_beams + 3), dtype=np.float32)
    obs[0, 0] = distance / cfg.range_max
    return obs


def test_straight_arcs_clear_a_point_ahead_by_hand():
    assert CONFIG.action_table()[STRAIGHT_SLOW] == (0.11, 0.0)
    assert CONFIG.action_table()[STRAIGHT_FAST] == (0.22, 0.0)
    clearance = ArcCheck(CONFIG, horizon=1.0, samples=4).clearance(obs_with_point_ahead(0.4))
    # held 1 s, the straight arcs end 0.11 and 0.22 m ahead: the point is 0.29 and 0.18 m off
    radius = CONFIG.robot.radius
    np.testing.assert_allclose(clearance[0, STRAIGHT_SLOW], 0.4 - 0.11 - radius, atol=1e-6)
    np.testing.assert_allclose(clearance[0, STRAIGHT_FAST], 0.4 - 0.22 - radius, atol=1e-6)
    actions = np.array([STRAIGHT_SLOW])  # the arcs of given actions alone: the same figures
    one = ArcCheck(CONFIG, 1.0, 4).clearance(obs_with_point_ahead(0.4), actions)
    assert one.shape == (1,) and one[0] == clearance[0, STRAIGHT_SLOW]
    # a point that returns nothing (beam at range_max) is no obstacle
    far = ArcCheck(CONFIG, 1.0, 4).clearance(np.ones((1, CONFIG.lidar.n_beams + 3), np.float32))
    assert (far > 100).all()


def test_the_shield_keeps_the_policys_ranking_among_safe_actions():
    shield = Shield(CONFIG, horizon=1.0)
    q = np.zeros((1, len(CONFIG.action_table())))
    q[0, STRAIGHT_FAST], q[0, STRAIGHT_SLOW] = 2.0, 1.0  # the policy wants full speed ahead
    assert shield.choose(q, obs_with_point_ahead(0.5))[0] == STRAIGHT_FAST  # room enough
    # 0.3 m ahead: full speed would leave 0.3 - 0.22 - 0.105 < 0, the slow one 0.085 m
    assert shield.choose(q, obs_with_point_ahead(0.3))[0] == STRAIGHT_SLOW
    # 0.2 m ahead nothing straight is safe; the shield takes the policy's best turn that is
    q[0, 0], q[0, 4] = 0.5, 0.4
    clearance = shield.arcs.clearance(obs_with_point_ahead(0.2))
    ok = clearance[0] > SHIELD_MARGIN
    assert not ok[STRAIGHT_SLOW] and not ok[STRAIGHT_FAST] and ok.any()
    expected = np.flatnonzero(ok)[np.argmax(q[0, ok])]
    assert shield.choose(q, obs_with_point_ahead(0.2))[0] == expected


def test_with_no_safe_action_the_given_turn_in_place_is_taken():
    scores = np.array([[5.0, 1.0, 0.0]])
    turn = np.array([4])
    assert best_admissible(scores, np.array([[-0.1, 0.015, 0.0]]), 0.01, turn)[0] == 1
    assert best_admissible(scores, np.array([[-0.1, 0.005, 0.0]]), 0.01, turn)[0] == 4
    assert best_admissible(scores, np.array([[0.2, 0.3, 0.4]]), 0.01, turn)[0] == 0


def test_when_no_arc_held_1_s_is_clear_the_best_held_half_as_long_is_taken():
    # a wall 0.19 m ahead: every 1 s arc reaches at least 0.073 m forward ((0.11, +-1.5)), so
    # none keeps 2 cm; held 0.5 s they reach x = v t or (v / w) sin(w t) at t = 0.125 .. 0.5
    cfg, d = CONFIG.lidar, 0.19
    angles = ArcCheck(CONFIG, 1.0, 4).beams
    cos = np.cos(angles)
    obs = np.ones((1, cfg.n_beams + 3), dtype=np.float32)
    obs[0, : cfg.n_beams] = np.where(cos > 0.05, d / np.maximum(cos, 1e-9) / cfg.range_max, 1.0)

    def reach(t: np.ndarray) -> np.ndarray:
        return np.array([[v * x if w == 0 else v / w * np.sin(w * x) for x in t]
                         for v, w in CONFIG.action_table()]).max(axis=1)

    assert (d - reach(np.arange(1, 5) / 4) - CONFIG.robot.radius < SHIELD_MARGIN).all()
    brief = d - reach(np.arange(1, 3) / 4) - CONFIG.robot.radius
    q = np.arange(len(CONFIG.action_table()), dtype=float)[None]  # the later, the better
    assert np.abs(brief - SHIELD_MARGIN).min() > 1e-3  # no action near the limit
    ok = brief > SHIELD_MARGIN
    assert ok.any() and not ok.all()
    shield = Shield(CONFIG, horizon=1.0)
    chosen = shield.choose(q, obs)[0]
    assert chosen == np.flatnonzero(ok).max()
    assert chosen < len(CONFIG.action_table())  # it drives, slowly, rather than turning


def test_the_turn_follows_the_policys_best_turn_else_the_open_side():
    arcs = ArcCheck(CONFIG, 1.0, 4)
    n_actions, b = len(CONFIG.action_table()), CONFIG.lidar.n_beams
    assert CONFIG.step_table()[n_actions:] == [(0.0, -1.5), (0.0, 1.5), (-0.11, 0.0)]
    ranges = np.full((1, b), 0.5)
    q = np.zeros((1, n_actions))
    q[0, 0] = 1.0  # (0.11, -1.5): a right turn
    assert arcs.turn(q, ranges, arcs.beams)[0] == n_actions
    q[0, 9] = 2.0  # (0.22, +1.5): left
    assert arcs.turn(q, ranges, arcs.beams)[0] == n_actions + 1
    q[0, STRAIGHT_FAST] = 3.0  # straight ahead: toward the more open side
    left = ranges.copy()
    left[0, 1 : b // 2] = 2.0  # beams 1 .. b/2 - 1 point left (counterclockwise)
    assert arcs.turn(q, left, arcs.beams)[0] == n_actions + 1
    right = ranges.copy()
    right[0, b // 2 + 1 :] = np.inf  # no return on the right: the range limit
    assert arcs.turn(q, right, arcs.beams)[0] == n_actions


def test_a_robot_boxed_in_turns_in_place_without_collision_then_drives_out():
    # a dead end 0.35 m wide, the robot's disc 0.045 m from its right wall, 0.095 m from its
    # left one and 0.065 m from its end
    walls = [{"type": "rect", "min": [0.0, 0.0], "max": [2.0, 0.85]},
             {"type": "rect", "min": [0.0, 1.2], "max": [2.0, 2.0]},
             {"type": "rect", "min": [1.17, 0.85], "max": [2.0, 1.2]}]
    scenario = parse_scenario({"arena": {"width": 2.0, "height": 2.0}, "start": [1.0, 1.0],
                               "start_heading": 0.0, "goal": [0.3, 1.0], "static": walls})
    env = BatchedNavEnv(scenario, 1, CONFIG.model_copy(update={"random_start": False}))
    obs, _ = env.reset(seed=0)
    shield = Shield(CONFIG, horizon=1.0)
    q = np.zeros((1, len(CONFIG.action_table())))
    q[0, STRAIGHT_FAST] = 1.0  # a policy that only wants to go ahead, into the wall
    q[0, 4] = 0.5  # then (0.11, +1.5)
    start = env.robot_pose[0]
    turned = 0
    for _ in range(8):
        action = shield.choose(q, obs)[0]
        if action < len(CONFIG.action_table()):
            break
        assert action == len(CONFIG.action_table()) + 1  # the policy goes straight: to the left,
        # the more open side
        obs, _, terminated, _, info = env.step(np.array([action]))
        assert not terminated[0] and not info["collision"][0]
        pose = env.robot_pose[0]
        np.testing.assert_allclose(pose[:2], start[:2], atol=1e-12)  # a turn in place
        turned += 1
        assert np.isclose(np.mod(pose[2] - start[2], 2 * np.pi), 1.5 * CONFIG.dt * turned)
    assert 1 <= turned < 8 and q[0, action] > 0  # it drives out once an arc is clear


def test_the_simulators_shield_rescans_densely_and_sees_a_corner_between_two_beams():
    # a box whose corner, 0.33 m ahead and 3 cm to the left, pokes between beams 0 and 1 (15
    # degrees apart); beam 1 hits its near face at (0.33, 0.088). By those beams the straight fast
    # arc (to 0.22 m ahead) keeps hypot(0.11, 0.088) - 0.105 = 0.036 m: admissible, but under
    # DENSE_CHECK; the corner itself leaves hypot(0.11, 0.03) - 0.105 = 0.009 m < the margin
    box = {"type": "rect", "min": [0.5 + 0.33, 1.03], "max": [1.2, 1.6]}
    scenario = parse_scenario({"arena": {"width": 3.0, "height": 2.0}, "start": [0.5, 1.0],
                               "start_heading": 0.0, "goal": [2.5, 1.0], "static": [box]})
    env = BatchedNavEnv(scenario, 1, CONFIG.model_copy(update={"random_start": False}))
    obs, _ = env.reset(seed=0)
    q = np.zeros((1, len(CONFIG.action_table())))
    q[0, STRAIGHT_FAST] = 1.0
    blind, seeing = Shield(CONFIG, horizon=1.0), Shield(CONFIG, horizon=1.0, beams=360)
    by_beams = blind.arcs.clearance(obs)[0, STRAIGHT_FAST]
    assert by_beams == pytest.approx(np.hypot(0.11, 0.33 * np.tan(np.radians(15))) - 0.105,
                                     abs=1e-4)
    assert SHIELD_MARGIN < by_beams < DENSE_CHECK
    assert blind.choose(q, obs, env)[0] == STRAIGHT_FAST
    dense = env.worlds.dense_scan(np.array([0]), 360)
    clearance = seeing.arcs.scan_clearance(dense, seeing.dense_angles)[0]
    assert clearance[STRAIGHT_FAST] == pytest.approx(np.hypot(0.11, 0.03) - 0.105, abs=3e-3)
    chosen = seeing.choose(q, obs, env)[0]
    assert chosen != STRAIGHT_FAST and clearance[chosen] > SHIELD_MARGIN
    # without an env (the robot's case: it passes its own scan) the policy's beams alone
    assert seeing.choose(q, obs)[0] == STRAIGHT_FAST
