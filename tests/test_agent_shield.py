"""The collision shield: arcs against scan points by hand, and the policy's ranking kept."""

from __future__ import annotations

import numpy as np

from agent.shield import SHIELD_MARGIN, ArcCheck, Shield, best_admissible
from sim.config import EnvConfig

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


def test_with_no_safe_action_the_clearest_is_taken():
    scores = np.array([[5.0, 1.0, 0.0]])
    assert best_admissible(scores, np.array([[-0.1, 0.005, 0.0]]), 0.01)[0] == 1
    assert best_admissible(scores, np.array([[0.2, 0.3, 0.4]]), 0.01)[0] == 0
