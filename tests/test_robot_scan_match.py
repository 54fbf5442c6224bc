"""The scan matcher against known truths: scans cast by the simulator's LiDAR at true poses
while the odometry drifts, a corridor whose length the scans cannot see, pose algebra."""

import math

import numpy as np
import pytest

from robot.frames import compose, relative
from robot.scan_match import ScanMatcher
from sim import lidar
from sim.scenario import load_scenario

ANGLES = np.arange(360) * 2 * math.pi / 360
RANGE_MAX = 3.5


def heading_error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(np.arctan2(np.sin(a - b), np.cos(a - b)))


def drifting_odometry(truth: np.ndarray, rng, turn_scale=1.05, bias=math.radians(0.3),
                      noise=math.radians(0.3), distance_scale=1.02) -> np.ndarray:
    """Odometry integrated from the true motions with a heading error (a share of each turn, a
    bias and noise per scan) and a distance scale error."""
    odo = [tuple(truth[0])]
    for k in range(1, len(truth)):
        fx, fy, dth = relative(tuple(truth[k - 1]), tuple(truth[k]))
        dth = dth * turn_scale + bias + rng.normal(0, noise)
        odo.append(compose(odo[-1], (fx * distance_scale, fy * distance_scale, dth)))
    return np.array(odo)


def test_compose_and_relative_are_inverse():
    rng = np.random.default_rng(0)
    for _ in range(100):
        a, b = tuple(rng.normal(0, 2, 3)), tuple(rng.normal(0, 2, 3))
        back = compose(a, relative(a, b))
        np.testing.assert_allclose(back[:2], b[:2], atol=1e-12)
        assert heading_error(np.array(back[2]), np.array(b[2])) < 1e-12


def test_a_scan_matched_to_itself_keeps_the_pose():
    room = load_scenario("test")
    pose = (room.width / 2, room.height / 2, 0.3)
    ranges = lidar.scan(np.array([pose[:2]]), np.array([pose[2]]), 360, room.geometry,
                        None, None, RANGE_MAX)[0].astype(float)  # fmt: skip
    ranges[ranges >= RANGE_MAX] = np.inf
    m = ScanMatcher()
    m.update(pose, ranges, ANGLES)
    np.testing.assert_allclose(m.update(pose, ranges, ANGLES), pose, atol=1e-6)
    assert m.matched > 200


def synthetic_drive(scenario: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A robot driving curves for 40 s (200 scans) in a room's static obstacles: its true poses,
    the 360-sample scans (1 cm noise) the simulator casts there, and an odometry that turns 5 %
    too far plus 0.3 degrees a scan (:func:`drifting_odometry`)."""
    room, rng = load_scenario(scenario), np.random.default_rng(1)
    truth, pose = [], (room.width / 2 + 0.6, room.height / 2, math.pi / 2)
    for k in range(200):
        truth.append(pose)
        w = 0.25 + 0.6 * math.sin(k / 15)
        pose = (pose[0] + 0.03 * math.cos(pose[2]), pose[1] + 0.03 * math.sin(pose[2]),
                pose[2] + 0.2 * w)  # fmt: skip
    t = np.array(truth)
    ranges = lidar.scan(t[:, :2].copy(), t[:, 2].copy(), 360, room.geometry, None, None,
                        RANGE_MAX).astype(float)  # fmt: skip
    ranges += rng.normal(0, 0.01, ranges.shape)
    ranges[ranges >= RANGE_MAX] = np.inf
    return t, drifting_odometry(t, rng), ranges


@pytest.mark.parametrize("scenario", ["test", "train", "E1-1"])
def test_scan_matching_keeps_a_drifting_odometry_near_the_truth(scenario):
    """The matched pose of :func:`synthetic_drive` stays near the truth where the odometry's is
    lost."""
    truth, odometry, ranges = synthetic_drive(scenario)
    m = ScanMatcher()
    matched = np.array([m.update(tuple(o), r, ANGLES) for o, r in zip(odometry, ranges)])
    odo_gap = np.hypot(*(odometry[:, :2] - truth[:, :2]).T)
    gap = np.hypot(*(matched[:, :2] - truth[:, :2]).T)
    assert odo_gap[-1] > 1.0 and heading_error(odometry[-1, 2], truth[-1, 2]) > math.radians(45)
    assert gap.max() < 0.25 and gap.max() < 0.2 * odo_gap.max()
    assert heading_error(matched[:, 2], truth[:, 2]).max() < math.radians(10)


def corridor_scan(pose) -> np.ndarray:
    """A scan between two endless walls at y = -0.5 and 0.5 m (no return beyond RANGE_MAX)."""
    s = np.sin(pose[2] + ANGLES)
    with np.errstate(divide="ignore"):
        r = np.where(s > 0, (0.5 - pose[1]) / s, (-0.5 - pose[1]) / s)
    return np.where((r > 0) & (r < RANGE_MAX), r, np.inf)


def test_along_a_corridor_the_matcher_keeps_the_odometrys_advance_and_corrects_its_heading():
    """The scans of an endless corridor cannot tell how far the robot went along it: the
    matched pose advances as the odometry says (20 % too far) and does not stick, while the
    heading the odometry loses (1 degree a scan) comes back from the walls."""
    truth = np.array([(0.05 * k, 0.0, 0.0) for k in range(50)])
    rng = np.random.default_rng(2)
    odometry = drifting_odometry(truth, rng, turn_scale=1.0, bias=math.radians(1.0), noise=0.0,
                                 distance_scale=1.2)  # fmt: skip
    m = ScanMatcher()
    matched = np.array([m.update(tuple(o), corridor_scan(t), ANGLES)
                        for o, t in zip(odometry, truth)])  # fmt: skip
    assert heading_error(odometry[-1, 2], 0.0) > math.radians(45)
    assert heading_error(matched[:, 2], 0.0).max() < math.radians(1)
    advance = np.diff(matched[:, 0])
    assert advance == pytest.approx(np.full(49, 0.06), abs=0.005)  # the odometry's 6 cm a scan
    assert np.abs(matched[:, 1]).max() < 0.02  # and across it the walls hold it
