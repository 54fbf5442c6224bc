"""The collision shield: arcs against scan points by hand, and the policy's ranking kept."""

from __future__ import annotations

import numpy as np

from agent.shield import SHIELD_MARGIN, ArcCheck, Shield, best_admissible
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


def test_the_turn_follows_the_policys_best_turn_else_the_open_side():
    arcs = ArcCheck(CONFIG, 1.0, 4)
    n_actions, b = len(CONFIG.action_table()), CONFIG.lidar.n_beams
    assert CONFIG.step_table()[n_actions:] == [(0.0, -1.5), (0.0, 1.5)]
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
