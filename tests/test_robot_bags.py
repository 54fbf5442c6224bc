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
from navdoe.errors import InputError
from robot import bags
from robot.decision import STOP
from robot.export import load_policy_folder
from robot.record import env_config, record
from robot.replay import replay
from sim import NavEnv
from sim.episode import record_episode

BAGS = Path(__file__).resolve().parents[2] / "shared" / "data" / "bags"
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


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("bags")
    (root / "room.yaml").write_text(ROOM)
    five_actions = TrainConfig.model_validate({"env": {"linear_speeds": [0.15]}})  # TURNS, 0.15
    save_policy(root / "seeker", goal_seeker_state(), five_actions)
    torch.manual_seed(11)
    save_policy(root / "random", QNetwork(27, 5, [32, 32]).state_dict(), five_actions)
    return root


@pytest.fixture(scope="module")
def recorded(root):
    """The goal seeker recorded in the room (mcap), and the simulator's own episode."""
    res = record(root / "seeker", root / "room_bag", scenario=str(root / "room.yaml"), seed=0)
    policy, meta = load_policy_folder(root / "seeker")
    env = NavEnv(str(root / "room.yaml"), env_config(meta, "seeker"))
    episode = record_episode(env, lambda obs: int(policy.act(obs)), seed=0)
    return res, episode


def read_bag(path: Path) -> dict[str, list]:
    """topic -> [(bag time, message)] with rosbags alone."""
    out: dict[str, list] = {}
    with AnyReader([path], default_typestore=HUMBLE) as reader:
        for conn, stamp, raw in reader.messages():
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


@pytest.fixture(scope="module")
def real_bags():
    if not BAGS.is_dir():
        pytest.skip(f"{BAGS} is absent")
    return BAGS


def test_neato_bag_replays_with_its_agreement(real_bags, root):
    out = replay(
        real_bags / "neato_drive_square",
        root / "random",
        root / "neato.csv",
        goal=(1.0, 0.0),
        write_bag=root / "neato_copy",
    )
    assert len(out.rows) == 185 == len(pd.read_csv(root / "neato.csv"))
    assert (out.scan_topic, out.odom_topic, out.cmd_topic) == ("/scan", "/odom", "/cmd_vel")
    a = out.agreement
    assert a.scans == 185 and 0.0 <= a.share <= 1.0 and a.mean_dv >= 0 and a.mean_dw >= 0
    assert a.share == pytest.approx(out.rows.agree.mean())
    assert out.skipped_topics == ("/accel", "/bump")
    assert set(out.rows.reason) <= {"policy", "goal"}


def test_hokuyo_bag_without_odometry(real_bags, root):
    bag = real_bags / "hokuyo_demo.bag"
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


def test_bad_bags_give_their_messages(root, tmp_path):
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
