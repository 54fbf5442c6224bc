"""The robot's decision logic without ROS: Decider (observation, staleness, goal, clamping) and the
node's parameters."""

import math

import numpy as np
import pytest

from agent.shield import SHIELD_MARGIN, Shield
from navdoe.errors import InputError
from robot.decision import STOP, Decider
from robot.metadata import PolicyMetadata
from robot.node import PARAMETERS, NodeSettings
from robot.numpy_policy import NumpyPolicy
from robot.scan import Scan
from sim.config import EnvConfig

TURNS = (-1.5, -0.75, 0.0, 0.75, 1.5)


def metadata(actions=tuple((0.15, w) for w in TURNS), **changes) -> PolicyMetadata:
    fields = dict(
        beam_angles=tuple(np.arange(24) * 2 * math.pi / 24),
        range_min=0.12,
        range_max=3.5,
        goal_distance_max=6.0,
        actions=actions,
        v_max=0.22,
        w_max=2.84,
        control_period=0.5,
        goal_tolerance=0.2,
        robot_radius=0.105,
        layers=(27, 4, len(actions)),
    )
    return PolicyMetadata(**{**fields, **changes})


def goal_seeker(meta: PolicyMetadata) -> NumpyPolicy:
    """Q(a) = cos(bearing - w_a dt): the action whose turn over one period best faces the goal.
    Hidden units relu(+-sin), relu(+-cos) carry sin and cos of the bearing through the ReLU."""
    w0 = np.zeros((4, 27))
    w0[0, 25], w0[1, 26], w0[2, 25], w0[3, 26] = 1, 1, -1, -1
    theta = np.array([w for _, w in meta.actions]) * meta.control_period
    w1 = np.stack([np.sin(theta), np.cos(theta), -np.sin(theta), -np.cos(theta)], axis=1)
    return NumpyPolicy([(w0, np.zeros(4)), (w1, np.zeros(len(theta)))])


def lds_scan(ranges=None) -> Scan:
    return Scan(
        np.full(360, np.inf) if ranges is None else ranges, 0.0, 2 * math.pi / 360, 0.12, 3.5
    )


def ready(goal=(2.0, 1.0), pose=(1.0, 1.0, 0.0), t=0.0, meta=None, **kwargs) -> Decider:
    meta = meta or metadata()
    d = Decider(goal_seeker(meta), meta, goal, **kwargs)
    d.on_scan(lds_scan(), t)
    d.on_odometry(pose, t)
    return d


@pytest.mark.parametrize(
    "goal, action",
    [((2.0, 1.0), 2), ((1.0, 2.0), 4), ((1.0, 0.0), 0), ((1.5, 1.18), 3), ((1.5, 0.82), 1)],
)
def test_turns_toward_the_goal(goal, action):
    """Robot at (1, 1) facing +x: a goal on its left (counterclockwise) turns it left (w > 0)."""
    d = ready(goal)
    decision = d.decide(0.0)
    assert (decision.action, decision.reason) == (action, "policy")
    assert (decision.v, decision.w) == (0.15, TURNS[action])


def test_observation_by_hand():
    ranges = np.full(360, np.inf)
    ranges[0], ranges[90], ranges[200] = 1.75, -np.inf, 2.8  # ahead, left (too close), off-beam
    d = ready(goal=(1.0, 3.0), pose=(1.0, 1.0, math.pi / 2))  # goal 2 m straight ahead
    d.on_scan(lds_scan(ranges), 0.0)
    obs = d.observation()
    expected = np.ones(27, dtype=np.float32)
    expected[0], expected[6] = 0.5, 0.12 / 3.5
    expected[24:] = [2.0 / 6.0, 0.0, 1.0]
    np.testing.assert_allclose(obs, expected, atol=1e-7)


def test_stops_when_scans_or_odometry_go_stale():
    d = ready(t=10.0)  # control period 0.5 s: stale after 1.0 s
    assert d.decide(11.0).reason == "policy"
    stale = d.decide(11.01)
    assert (stale.action, stale.v, stale.w, stale.reason) == (STOP, 0.0, 0.0, "stale odometry")
    d.on_odometry((1.0, 1.0, 0.0), 11.0)
    assert d.decide(11.01).reason == "stale scan"
    d.on_scan(lds_scan(), 11.0)
    assert d.decide(11.01).reason == "policy"


def test_stale_after_follows_the_setting():
    d = ready(stale_periods=4.0)
    assert d.decide(2.0).reason == "policy" and d.decide(2.01).reason == "stale odometry"


def test_stops_without_goal_odometry_or_scan():
    meta = metadata()
    d = Decider(goal_seeker(meta), meta)
    assert d.decide(0.0).reason == "no goal"
    d.set_goal((2.0, 1.0))
    assert d.decide(0.0).reason == "no odometry"
    d.on_odometry((1.0, 1.0, 0.0), 0.0)
    assert d.decide(0.0).reason == "no scan"
    d.on_scan(lds_scan(), 0.0)
    assert d.decide(0.0).reason == "policy"
    d.set_goal(None)
    assert d.decide(0.0).action == STOP


def test_stops_within_the_goal_tolerance():
    assert ready(goal=(1.0, 1.199)).decide(0.0).reason == "goal"
    assert ready(goal=(1.0, 1.201)).decide(0.0).reason == "policy"


def test_twists_are_clamped_to_the_limits():
    meta = metadata(actions=((0.3, -3.5), (-0.5, 0.1), (0.1, 4.0)))
    d = Decider(
        NumpyPolicy([(np.zeros((4, 27)), np.zeros(4)), (np.zeros((3, 4)), np.zeros(3))]), meta
    )
    assert [d.twist(a) for a in range(3)] == [(0.22, -2.84), (-0.22, 0.1), (0.1, 2.84)]
    slow = Decider(d.policy, meta, v_max=0.1, w_max=1.0)
    assert [slow.twist(a) for a in range(3)] == [(0.1, -1.0), (-0.1, 0.1), (0.1, 1.0)]
    assert slow.twist(STOP) == (0.0, 0.0)
    assert Decider(d.policy, meta, v_max=5.0).v_max == 0.22  # a parameter never raises the limit


def test_node_parameters(tmp_path):
    s = NodeSettings.from_parameters(
        {
            "policy": str(tmp_path),
            "goal_x": 1.5,
            "goal_y": -0.5,
            "sector_deg": 15.0,
            "max_linear": 0.1,
        }
    )
    assert s.goal == (1.5, -0.5) and s.policy == tmp_path
    assert s.sector == pytest.approx(math.pi / 12) and s.v_max == 0.1 and s.w_max is None
    assert (s.scan_topic, s.odom_topic, s.cmd_vel_topic, s.goal_topic) == (
        "/scan",
        "/odom",
        "/cmd_vel",
        "/goal_pose",
    )
    waiting = NodeSettings.from_parameters({"policy": str(tmp_path)})
    assert waiting.goal is None and waiting.sector is None and waiting.stale_periods == 2.0
    meta = metadata()
    decider = s.decider(goal_seeker(meta), meta)
    assert decider.goal == (1.5, -0.5) and decider.v_max == 0.1 and decider.stale_after == 1.0
    assert set(PARAMETERS) >= {"policy", "goal_x", "goal_y", "scan_topic", "odom_topic"}
    assert decider.planner == "none"
    mapped = NodeSettings.from_parameters(
        {"policy": str(tmp_path), "planner": "map", "scan_yaw_deg": 180.0}
    ).decider(goal_seeker(meta), meta)
    assert mapped.planner == "map" and mapped.scan_yaw == pytest.approx(math.pi)
    assert not mapped.shield and decider.shield_arcs is None
    shielded = NodeSettings.from_parameters({"policy": str(tmp_path), "shield": "true"})
    assert shielded.decider(goal_seeker(meta), meta).shield
    trained = metadata(training={"nav": {"shield": True}})
    assert waiting.decider(goal_seeker(trained), trained).shield  # the policy's nav.shield
    off = NodeSettings.from_parameters({"policy": str(tmp_path), "shield": "false"})
    assert not off.decider(goal_seeker(trained), trained).shield
    assert decider.matcher is None
    matching = NodeSettings.from_parameters({"policy": str(tmp_path), "scan_match": True})
    assert matching.decider(goal_seeker(meta), meta).matcher is not None


@pytest.mark.parametrize(
    "values, key",
    [
        ({"goal_x": 1.0}, "goal_x, goal_y"),
        ({"goal_x": 1.0, "goal_y": math.inf}, "goal_x, goal_y"),
        ({"sector_deg": -1.0}, "sector_deg"),
        ({"stale_periods": 0.0}, "stale_periods"),
        ({"max_linear": "fast"}, "max_linear"),
        ({"goal": 1.0}, "goal"),
        ({"planner": "astar"}, "planner"),
        ({"map_margin": 0.0}, "map_margin"),
        ({"scan_yaw_deg": math.inf}, "scan_yaw_deg"),
        ({"shield": "yes"}, "shield"),
        ({"scan_match": "true"}, "scan_match"),
    ],
)
def test_bad_node_parameters_name_the_parameter(values, key, tmp_path):
    with pytest.raises(InputError) as err:
        NodeSettings.from_parameters({"policy": str(tmp_path), **values})
    assert err.value.key == key


def test_the_node_needs_ros():
    try:
        import rclpy  # noqa: F401
    except ImportError:
        from robot.node import main

        with pytest.raises(InputError, match="rclpy"):
            main([])
    else:
        pytest.skip("rclpy is installed: the node would start")


def test_the_planner_comes_from_the_training_config_unless_given():
    meta = metadata(training={"nav": {"planner": "map", "lookahead": 0.3}})
    mapped = Decider(goal_seeker(meta), meta)
    assert mapped.planner == "map" and mapped.nav_config.lookahead == 0.3
    assert Decider(goal_seeker(meta), meta, planner="none").planner == "none"
    assert Decider(goal_seeker(metadata()), metadata()).planner == "none"
    with pytest.raises(ValueError, match="none, map"):
        Decider(goal_seeker(meta), meta, planner="astar")


def wall_decider(scan_yaw: float = 0.0) -> tuple[Decider, np.ndarray, np.ndarray]:
    """A Decider at the origin facing a wall across the way at x = 1 from y = -0.6 to 0.6 (a
    720-sample scan from a scanner turned by ``scan_yaw``), the goal (2, 0) behind it; the
    scan's angles in the robot's frame and its ranges."""
    angles = np.arange(720) * (2 * math.pi / 720) - math.pi
    hit = np.abs(np.tan(angles)) <= 0.6
    ranges = np.where(hit & (np.cos(angles) > 0), 1.0 / np.cos(angles), np.inf)
    scan = Scan(ranges, -math.pi - scan_yaw, 2 * math.pi / 720, 0.12, 3.5)
    meta = metadata(training={"nav": {"planner": "map", "lookahead": 0.4}})
    d = Decider(goal_seeker(meta), meta, (2.0, 0.0), scan_yaw=scan_yaw)
    d.on_scan(scan, 0.0)
    d.on_odometry((0.0, 0.0, 0.0), 0.0)
    return d, angles, ranges


def test_a_scanner_mounted_backwards_gives_the_same_decision_and_map():
    ahead, behind = wall_decider()[0], wall_decider(math.pi)[0]
    a, b = ahead.decide(0.0), behind.decide(0.0)
    assert a.action == b.action and a.waypoint == pytest.approx(b.waypoint, abs=1e-9)
    np.testing.assert_allclose(a.observation, b.observation, atol=1e-9)
    np.testing.assert_array_equal(ahead.navigator.map.score, behind.navigator.map.score)
    # unturned, the backwards scanner sees the wall behind: no detour
    wrong = Decider(behind.policy, behind.meta, (2.0, 0.0))
    wrong.on_scan(behind._scan[0], 0.0)
    wrong.on_odometry((0.0, 0.0, 0.0), 0.0)
    assert wrong.decide(0.0).action != a.action


def test_the_map_planner_sends_the_policy_around_a_wall_it_sees():
    d, angles, ranges = wall_decider()
    decision = d.decide(0.0)
    wx, wy = decision.waypoint
    # the waypoint lies about lookahead (0.4 m here) along a path that turns off the straight line
    assert 0.3 <= math.hypot(wx, wy) <= 0.55 and abs(wy) > 0.1
    distance, bearing = math.hypot(wx, wy), math.atan2(wy, wx)
    np.testing.assert_allclose(
        decision.observation[24:], [distance / 6.0, math.sin(bearing), math.cos(bearing)]
    )
    assert decision.action != 2  # not straight ahead at the goal
    nav = d.navigator
    a, r = angles[np.isfinite(ranges)], ranges[np.isfinite(ranges)]
    cells = nav.graph.cells(np.cos(a) * r, np.sin(a) * r)
    assert set(np.flatnonzero(nav.map.occupied[0])) == set(cells.tolist())
    # the map spans the square around start and goal, 2 m beyond
    assert nav.graph.origin == pytest.approx((-2.0, -3.0))
    assert nav.graph.shape == (60, 60)


ENV = EnvConfig()  # the simulator's actions: (0.11 | 0.22 m/s) x (-1.5, -0.75, 0, 0.75, 1.5)
FAST_AHEAD = 7  # (0.22, 0)


def env_metadata(**changes) -> PolicyMetadata:
    """The simulator's action table, radius and limits."""
    return metadata(
        actions=tuple(ENV.action_table()), robot_radius=ENV.robot.radius,
        range_max=ENV.lidar.range_max, v_max=ENV.robot.v_max, w_max=ENV.robot.w_max,
        layers=(27, 4, 10), **changes,
    )


def preferring(scores: np.ndarray) -> NumpyPolicy:
    """A policy whose Q-values are ``scores`` whatever it sees."""
    return NumpyPolicy([(np.zeros((4, 27)), np.zeros(4)), (np.zeros((len(scores), 4)), scores)])


# it wants speed, then little turning (left before right among equals)
SCORES = np.array([10 * v - abs(w) + 0.01 * w for v, w in ENV.action_table()])


def shielded_decider(ranges: np.ndarray, scan_yaw: float = 0.0, **kwargs) -> Decider:
    """A Decider trained with the shield (1 s horizon), at the origin, goal 2 m ahead, on a
    scan of ``len(ranges)`` samples all around starting straight ahead (in the robot frame)."""
    meta = env_metadata(training={"nav": {"shield": True, "shield_horizon": 1.0}})
    d = Decider(preferring(SCORES), meta, (2.0, 0.0), scan_yaw=scan_yaw, **kwargs)
    step = 2 * math.pi / len(ranges)
    d.on_scan(Scan(np.asarray(ranges, dtype=np.float64), -scan_yaw, step, 0.12, 3.5), 0.0)
    d.on_odometry((0.0, 0.0, 0.0), 0.0)
    return d


def line_ranges(n: int, normal: float, distance: float) -> np.ndarray:
    """An n-sample scan of a straight wall ``distance`` m away along direction ``normal``."""
    cos = np.cos(np.arange(n) * 2 * math.pi / n - normal)
    return np.where(cos > 0.05, distance / np.maximum(cos, 1e-9), np.inf)


def hand_clearance_of_a_wall_ahead(distance: float, horizon: float = 1.0) -> np.ndarray:
    """Each action's clearance from the line x = distance: the arc's points at horizon k / 4
    (k = 1..4) reach x = v t (w = 0) or (v / w) sin(w t), less the radius."""
    t = horizon * np.arange(1, 5) / 4
    x = [v * t if w == 0 else v / w * np.sin(w * t) for v, w in ENV.action_table()]
    return distance - np.max(x, axis=1) - ENV.robot.radius


def test_the_shield_turns_the_robot_away_from_a_wall_straight_ahead():
    clearance = hand_clearance_of_a_wall_ahead(0.2)
    assert np.abs(clearance - SHIELD_MARGIN).min() > 1e-3  # no action near the limit
    admissible = clearance > SHIELD_MARGIN
    assert not admissible[FAST_AHEAD] and admissible.any()
    expected = int(np.argmax(np.where(admissible, SCORES, -np.inf)))
    d = shielded_decider(line_ranges(360, 0.0, 0.2))
    decision = d.decide(0.0)
    assert (decision.action, decision.shielded, decision.reason) == (expected, True, "policy")
    assert decision.w != 0 and decision.v < 0.22  # slower, and turning
    assert (decision.v, decision.w) == ENV.action_table()[expected]
    # without the shield (the override, or a policy trained without) it drives into the wall
    for unshielded in (shielded_decider(line_ranges(360, 0.0, 0.2), shield=False),
                       ready(meta=env_metadata(), goal=(2.0, 0.0))):
        unshielded.policy = preferring(SCORES)
        unshielded.on_scan(lds_scan(line_ranges(360, 0.0, 0.2)), 0.0)
        assert (unshielded.decide(0.0).action, unshielded.decide(0.0).shielded) == (FAST_AHEAD,
                                                                                    False)


def test_boxed_in_the_shielded_robot_turns_in_place_toward_the_open_side():
    # every sample 0.13 m away (the disc 2.5 cm off) but the left half a little farther: no arc
    # is admissible, and the policy's favourite goes straight ahead, so the turn is to the left
    angles = np.arange(360) * 2 * math.pi / 360
    ranges = np.where(np.sin(angles) > 0, 0.16, 0.13)
    decision = shielded_decider(ranges).decide(0.0)
    n = len(ENV.action_table())
    assert (decision.action, decision.v, decision.w) == (n + 1, 0.0, 1.5)
    assert decision.shielded and ENV.step_table()[decision.action] == (0.0, 1.5)
    # the right side open instead: the clockwise turn
    decision = shielded_decider(np.where(np.sin(angles) < 0, 0.16, 0.13)).decide(0.0)
    assert (decision.action, decision.v, decision.w) == (n, 0.0, -1.5)


def test_the_shields_motions_after_the_actions_are_the_simulators_twists():
    # the two turns in place at the largest rate, then the back-up at the slowest speed
    decider = shielded_decider(np.full(360, 1.0))
    n = len(ENV.action_table())
    assert [decider.twist(n + k) for k in range(3)] == [(0.0, -1.5), (0.0, 1.5), (-0.11, 0.0)]
    assert [decider.twist(n + k) for k in range(3)] == ENV.step_table()[n:]


def test_a_wall_off_to_the_side_lets_the_greedy_action_pass():
    decision = shielded_decider(line_ranges(360, math.pi / 2, 0.25)).decide(0.0)
    assert (decision.action, decision.shielded) == (FAST_AHEAD, False)


def test_the_shield_sees_every_sample_of_the_real_scan():
    """A pole 0.3 m away at 7 degrees, between the policy's beams at 0 and 15: the policy's
    observation misses it, the shield on the 360 samples does not."""
    ranges = np.full(360, np.inf)
    ranges[7] = 0.3
    d = shielded_decider(ranges)
    decision = d.decide(0.0)
    assert (decision.observation[:24] == 1.0).all()
    assert decision.shielded and decision.action != FAST_AHEAD


@pytest.mark.parametrize("scan_yaw", [0.0, math.pi])
def test_the_robot_shield_agrees_with_the_simulators_on_the_same_scan(scan_yaw):
    """24 samples at the simulator's beam angles (from a scanner turned by scan_yaw): the
    Decider's admissible actions and choice are those of agent.shield.Shield on its
    observation."""
    sim = Shield(ENV, horizon=1.0)
    rng = np.random.default_rng(5)
    sizes = []
    for _ in range(40):
        ranges = rng.uniform(0.15, 0.6, 24)
        ranges[rng.random(24) < 0.5] = np.inf
        d = shielded_decider(ranges, scan_yaw)
        decision = d.decide(0.0)
        obs = decision.observation[None]
        np.testing.assert_allclose(obs[0, :24], np.minimum(ranges, 3.5) / 3.5, rtol=1e-6)
        robot = d.shield_arcs.scan_clearance(*d.shield_scan()) > SHIELD_MARGIN
        here = sim.arcs.clearance(obs) > SHIELD_MARGIN
        np.testing.assert_array_equal(robot, here)
        assert decision.action == sim.choose(SCORES[None], obs)[0]
        sizes.append(robot.sum())
    assert min(sizes) < 10 and max(sizes) == 10  # some scans veto actions, some none


def test_with_foresight_the_robots_shield_sees_a_disc_coming():
    from sim import lidar

    def disc(x: float) -> np.ndarray:  # a 0.12 m disc x m straight ahead, nothing else
        return lidar.scan(np.zeros((1, 2)), np.zeros(1), 360, None, np.array([[[x, 0.0]]]),
                          np.array([0.12]), 3.5)[0].astype(np.float64)

    decisions = {}
    for foresight in (False, True):
        nav = {"shield": True, "shield_horizon": 1.0, "foresight": foresight}
        d = Decider(preferring(SCORES), env_metadata(training={"nav": nav}), (2.0, 0.0))
        for t, x in ((0.0, 0.565), (0.5, 0.515)):  # 0.1 m/s at the robot, which stands
            d.on_scan(Scan(disc(x), 0.0, 2 * math.pi / 360, 0.12, 3.5), t)
            d.on_odometry((0.0, 0.0, 0.0), t)
            decisions[foresight, t] = d.decide(t)
    # the first scan has none before it: both take the fast straight arc, 0.12 m clear
    assert decisions[False, 0.0].action == decisions[True, 0.0].action == FAST_AHEAD
    # then it keeps 0.515 - 0.22 - 0.225 = 0.07 m from the disc where it is, but not from where
    # the disc will be in 1 s: only the shield with foresight vetoes it
    assert decisions[False, 0.5].action == FAST_AHEAD
    assert decisions[True, 0.5].action != FAST_AHEAD and decisions[True, 0.5].shielded
