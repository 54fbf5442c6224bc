"""`doe robot record` and `doe robot replay`: bags read back with rosbags, the simulator's actions
reproduced from its bag, real bags from other robots, and bad bags."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from agent.config import TrainConfig
from agent.network import QNetwork
from agent.policy import save_policy
from agent.shield import SHIELD_MARGIN
from nav.scan_motion import ScanMotion
from navdoe.errors import InputError
from robot import bags
from robot.decision import STOP
from robot.export import load_policy_folder
from robot.record import env_config, record
from robot.replay import replay
from sim import NavEnv
from sim.episode import record_episode

BAGS = Path(__file__).parent / "data" / "bags"  # licences: tests/data/bags/README.md
ROOM = """
name: room
description: a 5 x 3 m room with one box
arena: {width: 5.0, height: 3.0}
start: [0.5, 0.5]
goal: [2.0, 1.7]
static:
  - {type: rect, min: [3.0, 0.3], max: [3.4, 0.8]}
moving: []
"""
WALLS = [
    (0, 0, 5, 0),
    (5, 0, 5, 3),
    (5, 3, 0, 3),
    (0, 3, 0, 0),
    (3.0, 0.3, 3.4, 0.3),
    (3.4, 0.3, 3.4, 0.8),
    (3.4, 0.8, 3.0, 0.8),
    (3.0, 0.8, 3.0, 0.3),
]
TURNS = (-1.5, -0.75, 0.0, 0.75, 1.5)
HUMBLE = get_typestore(Stores.ROS2_HUMBLE)


def goal_seeker_state() -> dict[str, torch.Tensor]:
    """A QNetwork (27 -> 4 -> 5) with Q(a) = cos(bearing - w_a dt): it drives to the goal."""
    w0 = torch.zeros(4, 27)
    w0[0, 25], w0[1, 26], w0[2, 25], w0[3, 26] = 1, 1, -1, -1
    theta = torch.tensor(TURNS) * 0.5
    w1 = torch.stack([theta.sin(), theta.cos(), -theta.sin(), -theta.cos()], dim=1)
    return {
        "net.0.weight": w0,
        "net.0.bias": torch.zeros(4),
        "net.2.weight": w1,
        "net.2.bias": torch.zeros(5),
    }


NEAREST_TURNS = tuple(np.linspace(-2.3, 2.3, 24))  # 24 actions at 0.15 m/s, one per beam


def nearest_beam_state() -> dict[str, torch.Tensor]:
    """A QNetwork (27 -> 24 -> 24) with Q(a) = -(range of beam a / range_max): its action is the
    index of the beam that reads the nearest obstacle (the first of equals)."""
    return {
        "net.0.weight": torch.eye(24, 27),
        "net.0.bias": torch.zeros(24),
        "net.2.weight": -torch.eye(24),
        "net.2.bias": torch.zeros(24),
    }


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("bags")
    (root / "room.yaml").write_text(ROOM)
    five_actions = TrainConfig.model_validate({"env": {"linear_speeds": [0.15]}})  # TURNS, 0.15
    save_policy(root / "seeker", goal_seeker_state(), five_actions)
    torch.manual_seed(11)
    save_policy(root / "random", QNetwork(27, 5, [32, 32]).state_dict(), five_actions)
    per_beam = {"env": {"linear_speeds": [0.15], "angular_rates": list(NEAREST_TURNS)}}
    save_policy(root / "nearest", nearest_beam_state(), TrainConfig.model_validate(per_beam))
    return root


@pytest.fixture(scope="module")
def recorded(root):
    """The goal seeker recorded in the room (mcap), and the simulator's own episode."""
    res = record(root / "seeker", root / "room_bag", scenario=str(root / "room.yaml"), seed=0)
    policy, meta = load_policy_folder(root / "seeker")
    env = NavEnv(str(root / "room.yaml"), env_config(meta, "seeker"))
    episode = record_episode(env, lambda obs: int(policy.act(obs)), seed=0)
    return res, episode


def read_bag(path: Path, topics: tuple[str, ...] | None = None) -> dict[str, list]:
    """topic -> [(bag time, message)] with rosbags alone (every topic, or ``topics``)."""
    out: dict[str, list] = {}
    with AnyReader([path], default_typestore=HUMBLE) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn, stamp, raw in reader.messages(connections=conns):
            out.setdefault(conn.topic, []).append((stamp, reader.deserialize(raw, conn.msgtype)))
        types = {c.topic: c.msgtype for c in reader.connections}
    out["types"] = types
    return out


def brute_scan(x: float, y: float, yaw: float) -> np.ndarray:
    """360 LDS-01 ranges in the room by ray-segment intersection, inf beyond 3.5 m."""
    out = []
    for i in range(360):
        a = yaw + i * 2 * math.pi / 360
        dx, dy = math.cos(a), math.sin(a)
        best = math.inf
        for x0, y0, x1, y1 in WALLS:
            ex, ey = x1 - x0, y1 - y0
            den = dx * ey - dy * ex
            if abs(den) < 1e-12:
                continue
            t = ((x0 - x) * ey - (y0 - y) * ex) / den
            u = ((x0 - x) * dy - (y0 - y) * dx) / den
            if t >= 0 and 0 <= u <= 1:
                best = min(best, t)
        out.append(math.inf if best > 3.5 else max(best, 0.12))
    return np.array(out)


def test_record_writes_the_turtlebot_topics(recorded):
    res, episode = recorded
    assert res.outcome == episode.outcome == "success"
    T = len(episode.rewards)
    assert len(res.actions) == T > 5
    bag = read_bag(res.path)
    assert bag["types"] == {
        "/scan": "sensor_msgs/msg/LaserScan",
        "/odom": "nav_msgs/msg/Odometry",
        "/tf": "tf2_msgs/msg/TFMessage",
        "/tf_static": "tf2_msgs/msg/TFMessage",
        "/goal_pose": "geometry_msgs/msg/PoseStamped",
        "/cmd_vel": "geometry_msgs/msg/Twist",
    }
    for topic in ("/scan", "/odom", "/tf", "/cmd_vel"):
        assert [s for s, _ in bag[topic]] == [k * 500_000_000 for k in range(T + 1)], topic
    for topic in ("/scan", "/odom", "/tf"):
        msgs = [m for _, m in bag[topic]]
        headers = [m.transforms[0].header if topic == "/tf" else m.header for m in msgs]
        assert [h.stamp.sec * 10**9 + h.stamp.nanosec for h in headers] == [
            s for s, _ in bag[topic]
        ]
    ((_, goal),) = bag["/goal_pose"]
    assert (goal.header.frame_id, goal.pose.position.x, goal.pose.position.y) == ("odom", 2.0, 1.7)
    assert len(bag["/tf_static"]) == 1

    for k, ((_, scan), (_, odom), (_, tf)) in enumerate(
        zip(bag["/scan"], bag["/odom"], bag["/tf"])
    ):
        x, y, theta = episode.poses[k]
        p, q = odom.pose.pose.position, odom.pose.pose.orientation
        assert (p.x, p.y) == (x, y)
        assert math.atan2(2 * q.w * q.z, 1 - 2 * q.z**2) == pytest.approx(theta, abs=1e-12)
        assert (odom.header.frame_id, odom.child_frame_id) == ("odom", "base_footprint")
        t = tf.transforms[0]
        assert (t.header.frame_id, t.child_frame_id) == ("odom", "base_footprint")
        assert (t.transform.translation.x, t.transform.translation.y) == (x, y)
        assert (scan.angle_min, len(scan.ranges), scan.range_min, scan.range_max) == (
            0.0,
            360,
            np.float32(0.12),
            np.float32(3.5),
        )
        assert scan.angle_increment == np.float32(2 * math.pi / 360)
        expected = brute_scan(x, y, theta)
        both = np.isfinite(expected) & np.isfinite(scan.ranges)
        near_limit = np.abs(np.where(np.isfinite(expected), expected, 3.5) - 3.5) < 1e-3
        assert (np.isfinite(expected) == np.isfinite(scan.ranges))[~near_limit].all()
        np.testing.assert_allclose(scan.ranges[both], expected[both], atol=1e-4)
        assert np.isinf(scan.ranges).any() and both.sum() > 100
        # the agent's 24 beams are samples 0, 15, 30, ... of the 360
        np.testing.assert_array_equal(
            np.where(np.isinf(scan.ranges[::15]), 3.5, scan.ranges[::15]), episode.ranges[k]
        )

    twists = [(m.linear.x, m.angular.z) for _, m in bag["/cmd_vel"]]
    assert twists == [(0.15, TURNS[a]) for a in res.actions] + [(0.0, 0.0)]
    np.testing.assert_array_equal(res.poses, episode.poses)


def test_replay_reproduces_the_simulators_actions(recorded, root):
    res, _ = recorded
    out = replay(res.path, root / "seeker", root / "room.csv")
    rows = pd.read_csv(root / "room.csv")
    assert list(rows.columns[:4]) == ["time", "action", "v", "w"]
    T = len(res.actions)
    assert len(rows) == T + 1
    np.testing.assert_array_equal(rows.action[:T], res.actions)
    np.testing.assert_allclose(rows.time, np.arange(T + 1) * 0.5)
    assert rows.reason.iloc[-1] == "goal" and rows.action.iloc[-1] == STOP
    assert out.agreement.share == 1.0 and out.agreement.mean_dv == out.agreement.mean_dw == 0.0
    assert (out.scan_topic, out.odom_topic, out.cmd_topic) == ("/scan", "/odom", "/cmd_vel")


def test_record_replay_among_moving_obstacles_with_sqlite3(root):
    res = record(
        root / "random",
        root / "train_bag",
        scenario="train",
        storage="sqlite3",
        seed=4,
        max_steps=30,
    )
    assert (root / "train_bag" / "train_bag.db3").is_file()
    out = replay(
        root / "train_bag", root / "random", root / "train.csv", write_bag=root / "train_copy"
    )
    T = len(res.actions)
    np.testing.assert_array_equal(out.rows.action[:T], res.actions)
    copy = read_bag(root / "train_copy")
    assert [(s, m.linear.x, m.angular.z) for s, m in copy["/cmd_vel"]] == [
        (round(t * 1e9), v, w) for t, v, w in out.rows[["time", "v", "w"]].itertuples(index=False)
    ]
    original = read_bag(root / "train_bag")
    assert [(s, m.linear.x, m.angular.z) for s, m in copy["/cmd_vel_recorded"]] == [
        (s, m.linear.x, m.angular.z) for s, m in original["/cmd_vel"]
    ]
    for topic in ("/scan", "/odom", "/tf", "/goal_pose"):
        assert len(copy[topic]) == len(original[topic])
    np.testing.assert_array_equal(copy["/scan"][3][1].ranges, original["/scan"][3][1].ranges)


def neato_beams(ranges: np.ndarray) -> np.ndarray:
    """The 24 agent beams of a neato scan by hand: the bag's layout is 361 samples from -pi in
    steps of 1 degree, so the beam at 15 k degrees is sample 180 + 15 k (mod 360), and the beam
    straight behind (180 degrees) is samples 0 and 360 both, the nearer one. A sample reads if it
    is finite and within the scan's [0.02, 5.0] m; otherwise the beam sees nothing (inf)."""
    valid = np.where(np.isfinite(ranges) & (ranges >= 0.02) & (ranges <= 5.0), ranges, np.inf)
    beams = np.array([valid[(180 + 15 * k) % 360] for k in range(24)])
    beams[12] = min(valid[0], valid[360])
    return beams


def test_neato_bag_replays_its_scans_odometry_and_commands(root):
    bag = BAGS / "neato_drive_square"
    out = replay(
        bag, root / "nearest", root / "neato.csv", goal=(1.0, 0.0), write_bag=root / "neato_copy"
    )
    topics = ("/scan", "/odom", "/cmd_vel")
    raw = read_bag(bag, topics)
    scans, odoms, cmds = (raw[t] for t in topics)
    # the bag as its README describes it
    assert (len(scans), len(odoms), len(cmds)) == (185, 194, 365)
    layout = (361, np.float32(-math.pi), np.float32(math.pi / 180), np.float32(0.02), 5.0)
    for _, m in scans:
        assert (len(m.ranges), m.angle_min, m.angle_increment, m.range_min, m.range_max) == layout
    assert np.isinf([m.ranges for _, m in scans]).mean() > 0.5

    rows = out.rows
    assert rows.equals(pd.read_csv(root / "neato.csv"))
    assert (out.scan_topic, out.odom_topic, out.cmd_topic) == topics
    np.testing.assert_array_equal(rows.time, [t * 1e-9 for t, _ in scans])

    # each scan is decided at the latest odometry at or before it: "goal" within 0.2 m of (1, 0),
    # else the policy's action, the nearest of the 24 beams
    odom_t = np.array([t for t, _ in odoms])
    odom_xy = np.array([(m.pose.pose.position.x, m.pose.pose.position.y) for _, m in odoms])
    latest = [np.flatnonzero(odom_t <= t).max() for t, _ in scans]
    at_goal = np.hypot(*(odom_xy[latest] - (1.0, 0.0)).T) < 0.2
    np.testing.assert_array_equal(rows.reason, np.where(at_goal, "goal", "policy"))
    assert 0 < at_goal.sum() < 30
    ranges = np.array([neato_beams(np.asarray(m.ranges, dtype=np.float64)) for _, m in scans])
    nearest = np.argmin(np.clip(ranges, 0.12, 3.5), axis=1)
    np.testing.assert_array_equal(rows.action, np.where(at_goal, STOP, nearest))
    assert len(set(nearest[~at_goal])) >= 6  # the scans point the policy many ways
    policy_w = np.where(at_goal, 0.0, np.array(NEAREST_TURNS)[nearest])
    np.testing.assert_allclose(rows[["v", "w"]], np.stack([0.15 * ~at_goal, policy_w], axis=1))

    # each scan is paired with the recorded command nearest in time
    cmd_t = np.array([t for t, _ in cmds])
    cmd_vw = np.array([(m.linear.x, m.angular.z) for _, m in cmds])
    paired = cmd_vw[[np.abs(cmd_t - t).argmin() for t, _ in scans]]
    np.testing.assert_array_equal(rows[["recorded_v", "recorded_w"]], paired)
    # both twists map to the nearest of the 24 actions (or a stop) in v/0.22, w/2.84 units
    table = [(0.15, w) for w in NEAREST_TURNS] + [(0.0, 0.0)]

    def action_of(v: float, w: float) -> int:
        d = [((v - a) / 0.22) ** 2 + ((w - b) / 2.84) ** 2 for a, b in table]
        return STOP if int(np.argmin(d)) == 24 else int(np.argmin(d))

    agree = [action_of(*p) == action_of(*r) for p, r in zip(rows[["v", "w"]].to_numpy(), paired)]
    np.testing.assert_array_equal(rows.agree, agree)
    a = out.agreement
    assert (a.scans, a.share) == (185, pytest.approx(np.mean(agree)))
    assert a.mean_dv == pytest.approx(np.abs(rows.v - paired[:, 0]).mean())
    assert a.mean_dw == pytest.approx(np.abs(rows.w - paired[:, 1]).mean())

    # the copy: the policy's commands on /cmd_vel, the recorded ones renamed, custom types left out
    assert out.skipped_topics == ("/accel", "/bump")
    copy = read_bag(root / "neato_copy")
    assert {"/accel", "/bump"}.isdisjoint(copy) and len(copy["/scan"]) == 185
    assert [(t, m.linear.x, m.angular.z) for t, m in copy["/cmd_vel"]] == [
        (t, v, w) for (t, _), v, w in zip(scans, rows.v, rows.w)
    ]
    assert [(t, m.linear.x, m.angular.z) for t, m in copy["/cmd_vel_recorded"]] == [
        (t, *vw) for (t, _), vw in zip(cmds, cmd_vw.tolist())
    ]


def test_hokuyo_bag_without_odometry(root):
    bag = BAGS / "hokuyo_demo.bag"
    with pytest.raises(InputError, match="odometry"):
        replay(bag, root / "random", root / "hokuyo.csv")
    assert not (root / "hokuyo.csv").exists()
    out = replay(
        bag, root / "random", root / "hokuyo.csv", goal=(2.0, 0.5), write_bag=root / "hokuyo_copy"
    )
    assert len(out.rows) == 360 and out.odom_topic is None and out.agreement is None
    assert (out.rows.reason == "policy").all()
    copy, original = read_bag(root / "hokuyo_copy"), read_bag(bag)
    assert len(copy["/scan"]) == len(copy["/cmd_vel"]) == 360
    np.testing.assert_array_equal(copy["/scan"][10][1].ranges, original["/scan"][10][1].ranges)


def doe(*args) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "doe.cli", "robot", *map(str, args)], capture_output=True, text=True
    )


def test_bad_bags_give_their_messages(root, recorded, tmp_path):  # recorded: root/room_bag
    (tmp_path / "text.bag").write_text("not a bag")
    (tmp_path / "empty").mkdir()
    with bags.new_bag(tmp_path / "odom_only") as writer:
        conn = writer.add_connection("/odom", bags.ODOMETRY, typestore=bags.typestore())
        msg = bags.odometry(0, "odom", "base_footprint", (0.0, 0.0, 0.0), 0.0, 0.0)
        writer.write(conn, 0, bags.typestore().serialize_cdr(msg, bags.ODOMETRY))
    out = tmp_path / "out.csv"
    for bag, message in [
        (tmp_path / "text.bag", "readable by rosbags"),
        (tmp_path / "odom_only", "scan: a sensor_msgs/msg/LaserScan topic (found none)"),
    ]:
        res = doe("replay", bag, "--policy", root / "random", "--out", out)
        assert res.returncode == 2 and message in res.stderr, res.stderr
    cases = [
        (tmp_path / "empty", {}, "readable by rosbags"),
        (tmp_path / "missing", {}, "not found"),
        (root / "room_bag", {"scan_topic": "/laser"}, "/laser: a topic of this bag"),
        (
            root / "room_bag",
            {"odom_topic": "/scan"},
            "/scan: a topic of type nav_msgs/msg/Odometry",
        ),
        (root / "room_bag", {"write_bag": root / "room_bag"}, "does not exist yet"),
    ]
    for bag, options, message in cases:
        with pytest.raises(InputError, match=message):
            replay(bag, root / "random", out, **options)
    assert not out.exists()


def test_record_refuses_bad_input_and_writes_nothing(root, recorded, tmp_path):
    existing = doe("record", root / "seeker", "--out", root / "room_bag")
    assert existing.returncode == 2 and "does not exist yet" in existing.stderr
    with pytest.raises(InputError, match="no-such-world"):
        record(root / "seeker", tmp_path / "x", scenario="no-such-world")
    with pytest.raises(InputError, match="mcap, sqlite3"):
        record(root / "seeker", tmp_path / "y", storage="zip")
    assert list(tmp_path.iterdir()) == []


def test_neato_replay_with_the_map_planner_builds_the_map_and_follows_waypoints(root, tmp_path):
    from PIL import Image

    # the bag's /tf_static mounts its base_laser_link turned by 180 degrees on base_link
    bag, goal = BAGS / "neato_drive_square", (1.0, 0.0)
    # a short look-ahead: in this 1 m square the default one's waypoint is mostly the goal
    lookahead = 0.4
    short = TrainConfig.model_validate(
        {"env": {"linear_speeds": [0.15]}, "nav": {"lookahead": lookahead}}
    )
    save_policy(tmp_path / "seeker", goal_seeker_state(), short)
    out = replay(
        bag, tmp_path / "seeker", tmp_path / "map.csv", goal=goal, planner="map",
        map_png=tmp_path / "map.png", scan_yaw=math.pi,
    )
    rows = out.rows
    acted = rows.reason == "policy"
    assert acted.sum() > 100
    raw = read_bag(bag, ("/scan", "/odom"))
    odom_t = np.array([t for t, _ in raw["/odom"]])
    poses = np.array([
        (m.pose.pose.position.x, m.pose.pose.position.y,
         2 * math.atan2(m.pose.pose.orientation.z, m.pose.pose.orientation.w))
        for _, m in raw["/odom"]
    ])
    # brute force: every valid return within the policy's 3.5 m, at the latest odometry pose,
    # of the scans the policy acted on, in the cells of the map's grid
    nav = out.navigator
    (x0, y0), cell, (h, w) = nav.graph.origin, nav.graph.cell, nav.graph.shape
    endpoint_cells, latest = set(), []
    for (t, m), used in zip(raw["/scan"], acted, strict=True):
        pose = poses[np.flatnonzero(odom_t <= t).max()]
        latest.append(pose)
        if not used:
            continue
        r = np.asarray(m.ranges, dtype=np.float64)
        a = m.angle_min + m.angle_increment * np.arange(len(r)) + pose[2] + math.pi
        ok = np.isfinite(r) & (r >= 0.02) & (r < 3.5)
        i = np.floor((pose[1] + r[ok] * np.sin(a[ok]) - y0) / cell).astype(int)
        j = np.floor((pose[0] + r[ok] * np.cos(a[ok]) - x0) / cell).astype(int)
        inside = (i >= 0) & (i < h) & (j >= 0) & (j < w)
        endpoint_cells |= set((i[inside] * w + j[inside]).tolist())
    occupied = set(np.flatnonzero(nav.map.occupied[0]).tolist())
    assert len(occupied) > 80 and occupied <= endpoint_cells  # only returns mark a cell
    # the room is static: without seeking moving returns most cells stay; the real scans of a
    # turning robot make some returns look moving (odometry and scan do not quite agree), and
    # their cells are forgotten, but few (nav/occupancy.py keeps cells of full evidence)
    untracking = short.model_copy(update={"nav": short.nav.model_copy(update={"moving_range": 0})})
    save_policy(tmp_path / "still", goal_seeker_state(), untracking)
    still = replay(
        bag, tmp_path / "still", tmp_path / "still.csv", goal=goal, planner="map", scan_yaw=math.pi
    ).navigator
    untracked = set(np.flatnonzero(still.map.occupied[0]).tolist())
    assert untracked <= endpoint_cells and len(untracked) > 0.5 * len(endpoint_cells)
    assert occupied <= untracked and len(occupied) > 0.8 * len(untracked)
    # the policy (it turns toward the goal it sees) followed waypoints, not the goal
    pose = np.array(latest)[acted]
    wx, wy = rows.waypoint_x[acted].to_numpy(), rows.waypoint_y[acted].to_numpy()
    # a waypoint lies lookahead along the path from the path point nearest the robot, and the
    # robot within lookahead of its path (else it replans from where it stands)
    assert np.hypot(wx - pose[:, 0], wy - pose[:, 1]).max() <= 2 * lookahead + cell
    assert (np.hypot(wx - goal[0], wy - goal[1]) > 0.2).mean() > 0.5

    def seeker(tx, ty):
        bearing = np.arctan2(ty - pose[:, 1], tx - pose[:, 0]) - pose[:, 2]
        return np.argmax(np.cos(bearing[:, None] - np.array(TURNS) * 0.5), axis=1)

    np.testing.assert_array_equal(rows.action[acted], seeker(wx, wy))
    assert (seeker(*goal) != rows.action[acted].to_numpy()).any()
    with Image.open(tmp_path / "map.png") as image:
        pixels = np.asarray(image.convert("RGB")).astype(int)
    assert image.format == "PNG"
    red = (pixels[..., 0] > 200) & (pixels[..., 1] < 180) & (pixels[..., 2] < 180)
    assert red.sum() > 1000  # the occupied cells are drawn


def test_scan_matching_keeps_the_neato_rooms_walls_in_the_map(root, tmp_path):
    """The Neato bag's static room, replayed with the map planner: at the odometry's poses the
    tracker takes many wall returns of the turning robot for moving ones and maps them for that
    scan alone; at the scan-matched poses (``--scan-match``) more of the room stays, the rows
    carry the corrected pose, and the picture draws its trajectory."""
    from PIL import Image

    bag, goal = BAGS / "neato_drive_square", (1.0, 0.0)
    cfg = TrainConfig.model_validate({"env": {"linear_speeds": [0.15]}})
    save_policy(tmp_path / "seeker", goal_seeker_state(), cfg)
    still_cfg = cfg.model_copy(update={"nav": cfg.nav.model_copy(update={"moving_range": 0})})
    save_policy(tmp_path / "still", goal_seeker_state(), still_cfg)
    kept = {}
    for matched in (False, True):
        maps = {}
        for name in ("seeker", "still"):
            out = replay(
                bag, tmp_path / name, tmp_path / f"{name}{matched}.csv", goal=goal,
                planner="map", scan_yaw=math.pi, scan_match=matched,
                map_png=tmp_path / f"{name}{matched}.png",
            )  # fmt: skip
            maps[name] = set(np.flatnonzero(out.navigator.map.occupied[0]).tolist())
        kept[matched] = len(maps["seeker"] & maps["still"]) / len(maps["still"])
        assert ("x" in out.rows) == matched and ("yaw" in out.rows) == matched
    assert kept[True] > kept[False] + 0.05 and kept[True] > 0.9
    rows = out.rows[out.rows.reason == "policy"]
    raw = read_bag(bag, ("/odom",))
    final = raw["/odom"][-1][1].pose.pose.position
    # the wheels' distance is kept: the corrected track ends within 0.3 m of the odometry's
    assert math.hypot(rows.x.iloc[-1] - final.x, rows.y.iloc[-1] - final.y) < 0.3
    with Image.open(tmp_path / "stillTrue.png") as image:
        assert image.format == "PNG"
    cli = tmp_path / "cli.csv"
    res = doe("replay", bag, "--policy", tmp_path / "seeker", "--out", cli, "--goal", "1,0",
              "--planner", "map", "--scan-yaw", "180", "--scan-match")  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert pd.read_csv(cli)[["x", "y", "yaw"]].equals(out.rows[["x", "y", "yaw"]])


def test_replay_refuses_a_bad_planner_with_one_message(root, tmp_path):
    bag, out = BAGS / "neato_drive_square", tmp_path / "out.csv"
    res = doe("replay", bag, "--policy", root / "seeker", "--out", out, "--goal", "1,0",
              "--planner", "astar")
    assert res.returncode == 2 and "--planner" in res.stderr and "none, map" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    with pytest.raises(InputError, match="--map-png"):
        replay(bag, root / "seeker", out, goal=(1.0, 0.0), map_png=tmp_path / "map.png")
    assert list(tmp_path.iterdir()) == []


def test_replay_with_the_shield_writes_its_overrides(root, tmp_path):
    """The hokuyo bag (robot fixed at the origin, goal (1, 0)), `--shield` on a policy trained
    without it (``nav.shield_horizon`` 2 s, no foresight): where the shield overrides the goal
    seeker, by brute
    force the seeker's arc comes within the radius + SHIELD_MARGIN of a return and the chosen
    one's does not (or, where every arc does, the chosen one held half as long does not; where
    those all do too, it turns in place)."""
    nav = {"shield": False, "shield_horizon": 2.0, "foresight": False}  # the scan as it is
    guarded = TrainConfig.model_validate({"env": {"linear_speeds": [0.15]}, "nav": nav})
    save_policy(root / "guarded", goal_seeker_state(), guarded)
    bag, out = BAGS / "hokuyo_demo.bag", tmp_path / "shielded.csv"
    res = doe("replay", bag, "--policy", root / "guarded", "--out", out, "--goal", "1,0",
              "--shield")
    assert res.returncode == 0, res.stderr
    rows = pd.read_csv(out)
    plain = replay(bag, root / "guarded", tmp_path / "plain.csv", goal=(1.0, 0.0))
    assert "shielded" not in plain.rows  # the policy's nav.shield: off, no column
    override = rows.shielded.to_numpy()
    assert 0 < override.sum() < len(rows)
    assert f"{override.sum()} shield overrides" in " ".join(res.stdout.split())
    np.testing.assert_array_equal(rows.action[~override], plain.rows.action[~override])

    def clearance(action: int, scan, points: int = 4) -> float:
        t = 2.0 * np.arange(1, points + 1) / 4  # the arc's samples, the first `points` of them
        w = TURNS[action]
        x, y = (0.15 * t, 0 * t) if w == 0 else (0.15 / w * np.sin(w * t),
                                                 0.15 / w * (1 - np.cos(w * t)))
        r = np.asarray(scan.ranges, dtype=np.float64)
        a = scan.angle_min + scan.angle_increment * np.arange(len(r))
        ok = np.isfinite(r) & (r >= scan.range_min) & (r <= scan.range_max) & (r < 3.5 * 0.999)
        px, py = r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])
        return float(np.hypot(x[:, None] - px, y[:, None] - py).min()) - 0.105

    scans = read_bag(bag, ("/scan",))["/scan"]
    for i in np.flatnonzero(override):
        assert rows.action[i] != plain.rows.action[i]
        scan = scans[i][1]
        assert clearance(plain.rows.action[i], scan) <= SHIELD_MARGIN
        held = [clearance(a, scan) > SHIELD_MARGIN for a in range(len(TURNS))]
        brief = [clearance(a, scan, points=2) > SHIELD_MARGIN for a in range(len(TURNS))]
        if any(held):  # the best arc held 2 s that is clear (the seeker prefers straight)
            assert held[rows.action[i]]
        elif any(brief):  # none: the best held half as long
            assert brief[rows.action[i]]
        else:  # no arc clear: one of the turns in place after the 5 actions
            assert rows.action[i] >= len(TURNS) and (rows.v[i], abs(rows.w[i])) == (0.0, 1.5)

    # with foresight the shield decides otherwise only where the scan's points moved: the
    # tracker run over the bag's scans by hand (the robot stands at the origin) sees motion
    seeing = TrainConfig.model_validate({"env": {"linear_speeds": [0.15]},
                                         "nav": {**nav, "foresight": True}})
    save_policy(root / "seeing", goal_seeker_state(), seeing)
    foresight = replay(bag, root / "seeing", tmp_path / "seeing.csv", goal=(1.0, 0.0),
                       shield=True).rows
    motion, moved = None, []
    for _, scan in scans[: len(rows)]:
        r = np.asarray(scan.ranges, dtype=np.float64)
        r = np.where(np.isfinite(r) & (r >= scan.range_min) & (r <= scan.range_max), r, np.inf)
        a = scan.angle_min + scan.angle_increment * np.arange(len(r))
        motion = motion or ScanMotion(1, a, 3.5, guarded.env.dt)
        moved.append(motion.update(np.array([0]), np.zeros((1, 3)), r[None]).any())
    differ = foresight.action.to_numpy() != rows.action.to_numpy()
    assert differ.any() and np.asarray(moved)[differ].all()
