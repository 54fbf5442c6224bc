"""Odometry corrected by scan matching, for a robot whose wheels and scanner disagree.

A real robot's odometry drifts, most of all in heading: two scans of a static room put at their
odometry poses no longer overlap, and the map's tracker (:mod:`nav.moving`) takes the walls for
moving. :class:`ScanMatcher` aligns each scan to the one before it (point-to-line ICP, the
criterion of Censi's PL-ICP, by Gauss-Newton with Huber weights) with the odometry's pose as a
prior: tight in position (wheels measure distance well, and a scan matcher slides along walls
and corridors), loose in heading. The corrected pose is the odometry pose composed with the
correction of the last scan, what a SLAM system's ``map -> odom`` transform gives, without loop
closure. On the Neato bag of ``tests/data/bags`` the tracker then flags 9 % of the returns within
1.5 m of a static room as moving instead of 43 %; in the simulator, with a heading error of 5 %
of each turn and 0.3 degrees a scan, the pose stays within centimetres where the odometry's is
off by metres (``tests/test_robot_scan_match.py``). The simulator itself needs none: its odometry
is exact.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from robot.frames import Pose, compose, relative

GATE = (0.3, 0.1, 0.05)  # m: pairs farther apart are dropped, per phase of the iterations
HUBER = 0.02  # m: residuals beyond this weigh less (walkers, mixed pixels)
POINT_SD = 0.01  # m: a return's noise along its surface normal
MOVE_SD = 0.002  # m: the wheels' error in position per scan, in any direction (small: see above)
TURN_SD, TURN_SHARE = 0.02, 0.1  # its error in heading per scan: rad, plus this share of the turn
NORMAL_GAP = 0.1  # m: a neighbour farther away does not share a point's surface
MIN_PAIRS = 20  # fewer matched points: keep the odometry's pose
ITERATIONS = 15


class ScanMatcher:
    """Feed it each scan with its odometry pose (:meth:`update`); :meth:`pose` corrects any
    odometry pose by the correction of the last scan."""

    def __init__(self) -> None:
        self.offset: Pose = (0.0, 0.0, 0.0)  # corrected pose = compose(offset, odometry pose)
        self._reference: tuple[cKDTree, np.ndarray, np.ndarray] | None = None
        self._last: Pose | None = None  # the last scan's odometry pose
        self.matched = 0  # the last scan's matched points (0: the odometry's pose was kept)

    def pose(self, odometry: Pose) -> Pose:
        """``odometry`` corrected."""
        return compose(self.offset, odometry)

    def update(self, odometry: Pose, ranges: np.ndarray, angles: np.ndarray) -> Pose:
        """Match the scan ``ranges`` (m; inf or NaN: no return) at ``angles`` (rad, robot frame)
        taken at pose ``odometry`` against the scan before; the corrected pose."""
        ok = np.isfinite(ranges)
        points = np.stack([ranges[ok] * np.cos(angles[ok]), ranges[ok] * np.sin(angles[ok])], 1)
        pose = self.pose(odometry)
        if self._reference is not None and self._last is not None:
            pose = self._match(points, pose, relative(self._last, odometry)[2])
        self.offset = compose(pose, relative(odometry, (0.0, 0.0, 0.0)))  # pose, odometry^-1
        world = _transform(pose, points)
        normals, usable = _normals(world)
        self._reference = (cKDTree(world[usable]), world[usable], normals[usable])
        self._last = odometry
        return pose

    def _match(self, points: np.ndarray, guess: Pose, turned: float) -> Pose:
        """The pose that puts ``points`` (robot frame) on the reference scan's surfaces, pulled
        toward ``guess`` (the odometry's, after it ``turned`` rad since the last scan) as much
        as the odometry's error allows."""
        assert self._reference is not None
        tree, ref, normals = self._reference
        x = np.array(guess, dtype=np.float64)
        prior = np.array(guess, dtype=np.float64)
        turn_sd = TURN_SD + TURN_SHARE * abs(turned)
        info_prior = np.diag([MOVE_SD**-2, MOVE_SD**-2, turn_sd**-2])
        self.matched = 0
        for it in range(ITERATIONS):
            gate = GATE[min(it * len(GATE) // ITERATIONS, len(GATE) - 1)]
            world = _transform((x[0], x[1], x[2]), points)
            dist, found = tree.query(world, distance_upper_bound=gate)
            keep = np.isfinite(dist)
            j = np.asarray(found)[keep]
            if keep.sum() < MIN_PAIRS:
                self.matched = 0
                return guess
            w, q, n = world[keep], ref[j], normals[j]
            e = np.einsum("ij,ij->i", w - q, n)  # point-to-line residuals
            arm = w - x[:2]
            jac = np.stack([n[:, 0], n[:, 1], n[:, 1] * arm[:, 0] - n[:, 0] * arm[:, 1]], 1)
            weight = np.minimum(1.0, HUBER / np.maximum(np.abs(e), 1e-12)) / POINT_SD**2
            h = (jac * weight[:, None]).T @ jac + info_prior
            g = (jac * weight[:, None]).T @ e + info_prior @ (x - prior)
            step = -np.linalg.solve(h, g)
            x += step
            self.matched = int(keep.sum())
            if abs(step[0]) + abs(step[1]) < 1e-4 and abs(step[2]) < 1e-4:
                break
        return float(x[0]), float(x[1]), float(x[2])


def _transform(pose: Pose, points: np.ndarray) -> np.ndarray:
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return np.stack([pose[0] + c * points[:, 0] - s * points[:, 1],
                     pose[1] + s * points[:, 0] + c * points[:, 1]], 1)  # fmt: skip


def _normals(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals (n, 2) of the surfaces through consecutive ``points`` (in scan order), from
    the neighbours on either side within :data:`NORMAL_GAP`; whether each has one."""
    n = len(points)
    normals = np.zeros((n, 2))
    if n < 3:
        return normals, np.zeros(n, dtype=bool)
    before, after = np.roll(points, 1, axis=0), np.roll(points, -1, axis=0)
    near_b = np.hypot(*(points - before).T) < NORMAL_GAP
    near_a = np.hypot(*(after - points).T) < NORMAL_GAP
    usable = near_b & near_a
    tangent = after - before
    length = np.hypot(*tangent.T)
    usable &= length > 1e-9
    normals[usable] = np.stack([-tangent[usable, 1], tangent[usable, 0]], 1) / length[usable, None]
    return normals, usable
