"""Foresight for the collision shield, and the map's moving returns (:mod:`nav.moving`): how the
points of a scan move, from the scan before it.

A robot's odometry puts two consecutive scans in one (odometry) frame; a point of a static surface
then lies where the previous scan saw that surface, a point of a moving obstacle has moved. Each
tracked point of the new scan (within a tracking range: the shield's :data:`TRACK_RANGE`) is matched
to the nearest point of the previous one within :data:`MAX_SHIFT` (what an obstacle moves in a
control period at most; a point without one is left out). The scan is cut into segments, runs of
neighbouring samples without a range step of :data:`SEGMENT_JUMP` (one object each, as far as a scan
can tell), and every point of a segment gets the segment's median displacement per control period.
The median keeps a wall static when part of it comes into view behind a passing obstacle; a segment
with fewer than :data:`MIN_POINTS` matches, or moving less than the LiDAR noise (:data:`MIN_SHIFT`),
does not move. The nearest-point match sees the motion along each point's surface normal: an
obstacle coming at the robot is seen at about its speed (a little under: the median over its visible
arc), one crossing the line of sight slower."""

from __future__ import annotations

import numpy as np
from numba import njit

TRACK_RANGE = 0.6  # m: points farther from the robot are not tracked (beyond the arcs' reach)
SEGMENT_JUMP = 0.06  # m: a range step this large between neighbouring samples separates objects
MIN_SHIFT = 0.01  # m per control period: a segment moving less is static (LiDAR noise ~0.01 m)
MAX_SHIFT = 0.12  # m per control period: the farthest a point is matched (0.24 m/s at 0.5 s)
MIN_POINTS = 8  # tracked points a segment needs for a velocity


class ScanMotion:
    """The previous dense scan of each of N worlds (odometry frame), and from it the velocity of
    every point of the next within ``track_range`` (m): ``update`` gives (k, P, 2) m/s in the
    robot's frame, for scans ``dt`` seconds apart."""

    def __init__(
        self,
        num_worlds: int,
        angles: np.ndarray,
        range_max: float,
        dt: float,
        track_range: float = TRACK_RANGE,
    ) -> None:
        self.angles = np.asarray(angles, dtype=np.float64)
        self.range_max, self.dt = float(range_max), float(dt)
        self.track_range = float(track_range)
        p = len(self.angles)
        self.prev_x = np.full((num_worlds, p), np.nan)
        self.prev_y = np.full((num_worlds, p), np.nan)
        self.valid = np.zeros(num_worlds, dtype=bool)
        # whether the last sample neighbours the first (a full turn), so segments may wrap
        step = np.median(np.diff(self.angles)) if p > 1 else 2 * np.pi
        self.closed = bool(abs(np.mod(self.angles[0] - self.angles[-1], 2 * np.pi) - step) < 1e-6)

    def forget(self, rows: np.ndarray) -> None:
        """Worlds ``rows`` have no previous scan (a new episode, or no scan taken this step)."""
        self.valid[rows] = False

    def keep(self, rows: np.ndarray) -> None:
        """Go on with worlds ``rows`` alone."""
        self.prev_x, self.prev_y = self.prev_x[rows], self.prev_y[rows]
        self.valid = self.valid[rows]

    def update(self, rows: np.ndarray, pose: np.ndarray, ranges: np.ndarray) -> np.ndarray:
        """Velocities (k, P, 2) (m/s, robot frame) of the points of scans ``ranges`` (k, P) taken
        at ``pose`` (k, 3) in worlds ``rows`` (0 where a world has no previous scan); the scans
        become the worlds' previous ones."""
        rows = np.asarray(rows, dtype=np.intp)
        r = np.ascontiguousarray(ranges, dtype=np.float64)
        x, y = np.empty(r.shape), np.empty(r.shape)
        velocity = np.zeros((*r.shape, 2))
        _track(
            r, self.angles, self.range_max * 0.999, np.ascontiguousarray(pose, np.float64),
            self.prev_x[rows], self.prev_y[rows], self.valid[rows], 1.0 / self.dt, self.closed,
            self.track_range, x, y, velocity,
        )  # fmt: skip
        self.prev_x[rows], self.prev_y[rows], self.valid[rows] = x, y, True
        return velocity


RING_I = np.array([0, -1, -1, -1, 0, 0, 1, 1, 1])  # a cell, then the 8 around it
RING_J = np.array([0, -1, 0, 1, -1, 1, -1, 0, 1])


@njit(cache=True, nogil=True)
def _track(
    r: np.ndarray,
    angles: np.ndarray,
    hit_below: float,
    pose: np.ndarray,
    qx: np.ndarray,
    qy: np.ndarray,
    valid: np.ndarray,
    rate: float,
    closed: bool,
    track_range: float,
    x: np.ndarray,
    y: np.ndarray,
    out: np.ndarray,
) -> None:
    """For scans ``r`` (k, P) at ``angles`` from ``pose`` (k, 3): their points in the odometry
    frame into ``x``, ``y`` (NaN where no return, a range of ``hit_below`` or more), and where
    ``valid``, each point's velocity within ``track_range`` (its segment's median displacement
    from the previous points ``qx``, ``qy`` times ``rate``, rotated into the robot frame) into
    ``out`` (k, P, 2). Where
    the scans are ``closed`` (a full turn) a segment may run on from the last sample to the first.

    A point's match is the nearest previous point within :data:`MAX_SHIFT` (found through a
    grid of ``MAX_SHIFT`` cells around the robot); a point without one is not counted."""
    k, p = r.shape
    half = track_range + MAX_SHIFT
    grid = int(np.ceil(2 * half / MAX_SHIFT))  # cells a side of the match grid
    cells = grid * grid
    cos_a, sin_a = np.cos(angles), np.sin(angles)
    head = np.empty(cells + 1, dtype=np.int64)  # previous points sorted by cell (counting sort)
    order = np.empty(p, dtype=np.int64)
    fill = np.empty(cells, dtype=np.int64)
    cell_of = np.empty(p, dtype=np.int64)
    dx, dy = np.empty(p), np.empty(p)
    matched = np.zeros(p, dtype=np.bool_)
    bx, by = np.empty(p), np.empty(p)
    run = np.empty(p, dtype=np.int64)
    for g in range(k):
        px, py, c, s = pose[g, 0], pose[g, 1], np.cos(pose[g, 2]), np.sin(pose[g, 2])
        for j in range(p):
            if r[g, j] < hit_below:
                u, v = r[g, j] * cos_a[j], r[g, j] * sin_a[j]
                x[g, j], y[g, j] = px + c * u - s * v, py + s * u + c * v
            else:
                x[g, j], y[g, j] = np.nan, np.nan
        if not valid[g]:
            continue
        head[:] = 0
        for j in range(p):  # bin the previous points near the robot
            cell_of[j] = -1
            ex, ey = qx[g, j] - px + half, qy[g, j] - py + half
            if np.isfinite(ex) and 0.0 <= ex < 2 * half and 0.0 <= ey < 2 * half:
                ci = min(int(ey / MAX_SHIFT), grid - 1) * grid + min(int(ex / MAX_SHIFT), grid - 1)
                cell_of[j] = ci
                head[ci + 1] += 1
        for ci in range(cells):
            head[ci + 1] += head[ci]
        fill[:] = head[:-1]
        for j in range(p):
            if cell_of[j] >= 0:
                order[fill[cell_of[j]]] = j
                fill[cell_of[j]] += 1
        for j in range(p):  # match the tracked points
            matched[j] = False
            if not r[g, j] < track_range:
                continue
            ex, ey = x[g, j] - px + half, y[g, j] - py + half
            ci, cj = int(ey / MAX_SHIFT), int(ex / MAX_SHIFT)
            best = MAX_SHIFT * MAX_SHIFT
            lx, ly = ex - cj * MAX_SHIFT, ey - ci * MAX_SHIFT  # to the cell's sides
            edge = min(lx, ly, MAX_SHIFT - lx, MAX_SHIFT - ly)
            for w in range(9):  # its own cell, then the others that may hold a nearer point
                ii, jj = ci + RING_I[w], cj + RING_J[w]
                if w:
                    if best <= edge * edge:
                        break
                    if not (0 <= ii < grid and 0 <= jj < grid):
                        continue
                    gx = max(jj * MAX_SHIFT - ex, 0.0, ex - (jj + 1) * MAX_SHIFT)
                    gy = max(ii * MAX_SHIFT - ey, 0.0, ey - (ii + 1) * MAX_SHIFT)
                    if gx * gx + gy * gy >= best:
                        continue
                cell = ii * grid + jj
                for t in range(head[cell], head[cell + 1]):
                    q = order[t]
                    fx, fy = x[g, j] - qx[g, q], y[g, j] - qy[g, q]
                    d = fx * fx + fy * fy
                    if d < best:
                        best, dx[j], dy[j], matched[j] = d, fx, fy, True
        # segments: runs of returns without a range step, walked from a break so none wraps
        start = 0
        for j in range(p if closed else 0):
            if not r[g, j] < hit_below or abs(r[g, j] - r[g, (j - 1) % p]) > SEGMENT_JUMP:
                start = j
                break
        length = n = 0
        for t in range(p + 1):
            j = (start + t) % p
            ends = t == p or not r[g, j] < hit_below or (
                length > 0 and abs(r[g, j] - r[g, (j - 1) % p]) > SEGMENT_JUMP
            )
            if ends and length:
                mx = np.median(bx[:n]) if n >= MIN_POINTS else 0.0
                my = np.median(by[:n]) if n >= MIN_POINTS else 0.0
                shift = np.hypot(mx, my)
                if MIN_SHIFT <= shift <= MAX_SHIFT:  # into the robot frame, per second
                    vx, vy = (c * mx + s * my) * rate, (c * my - s * mx) * rate
                    for u in range(length):
                        out[g, run[u], 0], out[g, run[u], 1] = vx, vy
                length = n = 0
            if t == p or not r[g, j] < hit_below:
                continue
            run[length] = j
            length += 1
            if matched[j]:
                bx[n], by[n] = dx[j], dy[j]
                n += 1
