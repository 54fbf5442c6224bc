"""Scan matching on the robot side (robot/scan_match.py): what it does to the Neato bag's map and
moving returns, how near the truth it keeps a drifting odometry in the simulator, its time.

    .venv/bin/python bench/bench_scan_match.py

1. The Neato bag (tests/data/bags/neato_drive_square, a static room; its scanner mounted
   backwards): of the returns within ``nav.moving_range`` (1.5 m), how many the map's tracker
   flags as moving at the odometry's poses and at the scan-matched ones; the replayed map's
   cells (a goal seeker driven to (1, 0) with the map planner) without tracking, and how many
   of them stay with it.
2. Synthetic truth: 200 scans (360 samples, 1 cm noise) cast by the simulator's LiDAR at true
   poses of a robot driving curves in a room's static obstacles, the odometry turning 5 % too
   far plus 0.3 degrees a scan: the largest position and heading errors of each pose.
3. Milliseconds per matched scan (360 samples).
"""

from __future__ import annotations

import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from test_robot_bags import goal_seeker_state  # noqa: E402
from test_robot_scan_match import ANGLES, heading_error, synthetic_drive  # noqa: E402

from agent.config import TrainConfig  # noqa: E402
from agent.policy import save_policy  # noqa: E402
from nav.config import NavConfig  # noqa: E402
from nav.moving import MovingReturns  # noqa: E402
from robot import bags  # noqa: E402
from robot.frames import pose_from_odometry  # noqa: E402
from robot.replay import replay  # noqa: E402
from robot.scan import Scan, sample_angles, sample_ranges  # noqa: E402
from robot.scan_match import ScanMatcher  # noqa: E402

BAG = ROOT / "tests" / "data" / "bags" / "neato_drive_square"


def neato_scans() -> tuple[list[tuple[float, float, float]], np.ndarray, np.ndarray]:
    """The bag's scans (ranges, inf: none), their angles in the robot frame, and the latest
    odometry pose at each."""
    odom, scans = [], []
    with bags.open_bag(BAG) as reader:
        topics = {c.topic: c for c in reader.connections}
        for conn, _, raw in reader.messages(connections=[topics["/odom"], topics["/scan"]]):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == "/odom":
                odom.append(pose_from_odometry(msg))
            elif odom:
                scans.append((odom[-1], Scan.from_msg(msg)))
    first = scans[0][1]
    angles = sample_angles(first.angle_min, first.angle_increment, len(first.ranges)) + math.pi
    return [p for p, _ in scans], np.array([sample_ranges(s) for _, s in scans]), angles


def flagged(poses: np.ndarray, ranges: np.ndarray, angles: np.ndarray) -> float:
    """The share of returns within moving_range that the map's tracker flags as moving."""
    reach = NavConfig().moving_range
    tracker = MovingReturns(1, angles, 5.0, reach)
    hits = near = 0
    for pose, r in zip(poses, ranges):
        flags = tracker.flags(np.array([0]), pose[None], np.minimum(r, 5.0)[None])[0]
        hits += int((flags & (r < reach)).sum())
        near += int((r < reach).sum())
    return hits / near


def neato() -> None:
    odometry, ranges, angles = neato_scans()
    matcher = ScanMatcher()
    start = time.perf_counter()
    matched = [matcher.update(p, r, angles) for p, r in zip(odometry, ranges)]
    ms = 1e3 * (time.perf_counter() - start) / len(ranges)
    print(f"Neato bag, {len(ranges)} scans of {ranges.shape[1]} samples:")
    for name, poses in (("odometry", odometry), ("scan-matched", matched)):
        print(f"  {name} poses: {100 * flagged(np.array(poses), ranges, angles):.1f} % of the "
              "returns within 1.5 m flagged moving")
    config = TrainConfig.model_validate({"env": {"linear_speeds": [0.15]}})
    still = config.model_copy(update={"nav": config.nav.model_copy(update={"moving_range": 0})})
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        save_policy(folder / "tracked", goal_seeker_state(), config)
        save_policy(folder / "still", goal_seeker_state(), still)
        for match in (False, True):
            cells = {}
            for name in ("tracked", "still"):
                out = replay(BAG, folder / name, folder / f"{name}.csv", goal=(1.0, 0.0),
                             planner="map", scan_yaw=math.pi, scan_match=match)  # fmt: skip
                cells[name] = set(np.flatnonzero(out.navigator.map.occupied[0]).tolist())
            kept = len(cells["tracked"] & cells["still"])
            print(f"  replayed map, scan_match={match}: {len(cells['still'])} cells without "
                  f"tracking, {kept} ({100 * kept / len(cells['still']):.0f} %) kept with it")
    print(f"  {ms:.1f} ms per matched scan")


def synthetic(scenario: str) -> None:
    t, odometry, ranges = synthetic_drive(scenario)
    matcher = ScanMatcher()
    matched = np.array([matcher.update(tuple(o), r, ANGLES) for o, r in zip(odometry, ranges)])
    for name, poses in (("odometry", odometry), ("scan-matched", matched)):
        gap = np.hypot(*(poses[:, :2] - t[:, :2]).T).max()
        turn = math.degrees(heading_error(poses[:, 2], t[:, 2]).max())
        print(f"  {scenario}, {name}: position off by {100 * gap:.1f} cm at most, heading by "
              f"{turn:.1f} degrees")


def main() -> None:
    neato()
    print("Synthetic truth (200 scans, 40 s):")
    for scenario in ("test", "train", "E1-1"):
        synthetic(scenario)


if __name__ == "__main__":
    main()
