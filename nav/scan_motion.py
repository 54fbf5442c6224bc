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
WINDOW = 2  # rays each side of a point's nearest ray whose previous points are always compared


class ScanMotion:
    """The previous dense scan of each of N worlds (odometry frame), and from it the velocity of
    every point of the next within ``track_range`` (m): ``update`` gives (k, P, 2) m/s in the
    robot's frame, for scans ``dt`` seconds apart."""

    STATE = ("prev_x", "prev_y", "prev_pose", "valid")  # what the next update depends on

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
        self.prev_pose = np.zeros((num_worlds, 3))
        self.valid = np.zeros(num_worlds, dtype=bool)
        self.step = float(np.median(np.diff(self.angles))) if p > 1 else 2 * np.pi
        if p > 1 and not np.allclose(np.diff(self.angles), self.step, rtol=0, atol=1e-9):
            raise ValueError("ScanMotion needs evenly spaced scan angles")
        # whether the last sample neighbours the first (a full turn), so segments may wrap
        gap = np.mod(self.angles[0] - self.angles[-1], 2 * np.pi)
        self.closed = bool(abs(gap - self.step) < 1e-6)

    def forget(self, rows: np.ndarray) -> None:
        """Worlds ``rows`` have no previous scan (a new episode, or no scan taken this step)."""
        self.valid[rows] = False

    def keep(self, rows: np.ndarray) -> None:
        """Go on with worlds ``rows`` alone."""
        self.prev_x, self.prev_y = self.prev_x[rows], self.prev_y[rows]
        self.prev_pose, self.valid = self.prev_pose[rows], self.valid[rows]

    def update(self, rows: np.ndarray, pose: np.ndarray, ranges: np.ndarray) -> np.ndarray:
        """Velocities (k, P, 2) (m/s, robot frame) of the points of scans ``ranges`` (k, P) taken
        at ``pose`` (k, 3) in worlds ``rows`` (0 where a world has no previous scan); the scans
        become the worlds' previous ones."""
        velocity = np.zeros((*np.shape(ranges), 2))
        self._run(rows, pose, ranges, velocity, np.zeros((0, 0), dtype=bool))
        return velocity

    def moved(self, rows: np.ndarray, pose: np.ndarray, ranges: np.ndarray) -> np.ndarray:
        """(k, P) bool: where :meth:`update` would give a velocity other than 0 (it gives none)."""
        moved = np.zeros(np.shape(ranges), dtype=bool)
        self._run(rows, pose, ranges, np.zeros((0, 0, 2)), moved)
        return moved

    def _run(self, rows, pose, ranges, velocity, moved) -> None:
        """Track the scans into ``velocity`` or, where that is empty, ``moved``."""
        _track(
            np.ascontiguousarray(ranges, dtype=np.float64), self.angles, self.step,
            self.range_max * 0.999, np.ascontiguousarray(pose, np.float64),
            np.asarray(rows, dtype=np.intp), self.prev_x, self.prev_y, self.prev_pose, self.valid,
            1.0 / self.dt, self.closed, self.track_range, velocity, moved,
        )  # fmt: skip


@njit(cache=True, nogil=True)
def _track(
    r: np.ndarray,
    angles: np.ndarray,
    step: float,
    hit_below: float,
    pose: np.ndarray,
    rows: np.ndarray,
    qx: np.ndarray,
    qy: np.ndarray,
    qpose: np.ndarray,
    valid: np.ndarray,
    rate: float,
    closed: bool,
    track_range: float,
    out: np.ndarray,
    moved: np.ndarray,
) -> None:
    """For scans ``r`` (k, P) at ``angles`` from ``pose`` (k, 3) of worlds ``rows``: where the
    world's previous points ``qx``, ``qy`` (odometry frame) are ``valid``, each point's velocity
    within ``track_range`` (its segment's median displacement from the previous points times
    ``rate``, rotated into the robot frame) into ``out`` (k, P, 2), or, where ``out`` is empty,
    True into ``moved`` (k, P) for the points that move; then the scans' points
    (NaN where no return, a range of ``hit_below`` or more) become the worlds' previous ones.
    Where the scans are ``closed`` (a full turn) a segment may run on from the last sample to
    the first.

    A point's match is the nearest previous point within :data:`MAX_SHIFT`; a point without
    one is not counted. The previous points lie on the rays of ``angles`` (evenly ``step``
    apart) from ``qpose``: one on a ray is no nearer to the point than the ray's line is, or,
    on a ray more than a right angle off, than ``qpose`` is. So the search compares the points
    of the :data:`WINDOW` rays each side of the ray nearest the point's bearing (a loop without
    branches), and walks out beyond them, both ways, only while that bound, which grows with
    the angle, is below the nearest so far (rarely: the window's edge is WINDOW + 1/2 rays off
    the bearing). The same match as walking from the nearest ray (4.4 rays a point in E2-4,
    against 25-50 points in a grid of MAX_SHIFT cells), in about two thirds of the time."""
    k, p = r.shape
    cos_a, sin_a = np.cos(angles), np.sin(angles)
    # the samples' rays on a full turn of ``circle`` samples (past the last one: rays without one)
    circle = p if closed else int(np.ceil(2 * np.pi / step - 1e-9))
    ray_c, ray_s = np.empty(circle), np.empty(circle)
    ray_c[:p], ray_s[:p] = cos_a, sin_a
    for i in range(p, circle):
        ray_c[i], ray_s[i] = np.cos(angles[0] + i * step), np.sin(angles[0] + i * step)
    w = WINDOW
    edge = window_edge(step, circle, w)
    windowed = edge > 0
    # a previous point beyond the window is at least sqrt(rho2 * edge2) from a point at rho
    edge2 = np.sin(edge) ** 2 * (1.0 - 1e-6)
    # the previous points by ray, w rays of the turn repeated on each side (NaN: no point)
    wx, wy = np.full(circle + 2 * w, np.nan), np.full(circle + 2 * w, np.nan)
    near2 = np.empty(2 * w + 1)
    dx, dy = np.empty(p), np.empty(p)
    matched = np.zeros(p, dtype=np.bool_)
    bx, by = np.empty(p), np.empty(p)
    run = np.empty(p, dtype=np.int64)
    x, y = np.empty(p), np.empty(p)
    for g in range(k):
        row = rows[g]
        px, py, c, s = pose[g, 0], pose[g, 1], np.cos(pose[g, 2]), np.sin(pose[g, 2])
        for j in range(p):
            if r[g, j] < hit_below:
                u, v = r[g, j] * cos_a[j], r[g, j] * sin_a[j]
                x[j], y[j] = px + c * u - s * v, py + s * u + c * v
            else:
                x[j], y[j] = np.nan, np.nan
        if not valid[row]:  # nothing to match against
            qx[row], qy[row], valid[row] = x, y, True
            qpose[row] = pose[g]
            continue
        ox, oy = qpose[row, 0], qpose[row, 1]
        if windowed:
            wx[w : w + p], wy[w : w + p] = qx[row], qy[row]
            wx[:w], wy[:w] = wx[circle : circle + w], wy[circle : circle + w]
            wx[w + circle :], wy[w + circle :] = wx[w : 2 * w], wy[w : 2 * w]
        co, so = np.cos(qpose[row, 2]), np.sin(qpose[row, 2])
        guess, guessed_at = -1, 0  # the last tracked point's nearest ray, and its sample
        for j in range(p):  # match the tracked points
            matched[j] = False
            if not r[g, j] < track_range:
                continue
            vx, vy = x[j] - ox, y[j] - oy
            ux, uy = co * vx + so * vy, co * vy - so * vx  # in the previous scan's frame
            rho2 = ux * ux + uy * uy
            near = guess + j - guessed_at  # below 2 circle: no % (slow)
            near = near - circle if near >= circle else near
            i0 = _nearest_ray(ux, uy, ray_c, ray_s, near, guess >= 0)
            if i0 < 0:
                f = np.mod(np.arctan2(uy, ux) - angles[0], 2 * np.pi) / step
                i0 = int(np.floor(f + 0.5)) % circle
            guess, guessed_at = i0, j
            best, found, beyond = MAX_SHIFT * MAX_SHIFT, -w - 1, 0  # found: a ray, -w .. circle + w
            if windowed:  # rays i0 - w .. i0 + w: wx[i0 .. i0 + 2 w]
                for t in range(2 * w + 1):
                    fx, fy = x[j] - wx[i0 + t], y[j] - wy[i0 + t]
                    near2[t] = fx * fx + fy * fy
                for t in range(2 * w + 1):  # in the walk's order: i0, i0 + 1 .., i0 - 1 ..
                    u = w + t if t <= w else 2 * w - t
                    if near2[u] < best:
                        best, found = near2[u], i0 + u - w
                beyond = circle if best <= rho2 * edge2 else w + 1
            for way in (1, -1):  # out from the nearest ray: the bound grows, past it stop
                for t in range(max(beyond, 0 if way == 1 else 1), circle // 2 + 1):
                    i = i0 + way * t  # t <= circle / 2: one turn at most (% is slow)
                    i = i - circle if i >= circle else (i + circle if i < 0 else i)
                    cross = ray_c[i] * uy - ray_s[i] * ux
                    bound2 = cross * cross if ray_c[i] * ux + ray_s[i] * uy > 0 else rho2
                    if bound2 * (1.0 - 1e-9) >= best:
                        break
                    if i >= p:
                        continue
                    fx, fy = x[j] - qx[row, i], y[j] - qy[row, i]
                    d = fx * fx + fy * fy
                    if d < best:
                        best, found = d, i
            if found >= -w:
                i = found - circle if found >= circle else (found + circle if found < 0 else found)
                dx[j], dy[j], matched[j] = x[j] - qx[row, i], y[j] - qy[row, i], True
        # segments: runs of returns without a range step, walked from a break so none wraps
        start = 0
        for j in range(p if closed else 0):
            if not r[g, j] < hit_below or abs(r[g, j] - r[g, j - 1]) > SEGMENT_JUMP:
                start = j  # (r[g, -1]: the last sample, before the first on a full turn)
                break
        length = n = 0
        for t in range(p + 1):
            j = start + t if start + t < p else start + t - p
            ends = t == p or not r[g, j] < hit_below or (
                length > 0 and abs(r[g, j] - r[g, j - 1]) > SEGMENT_JUMP
            )
            if ends and length:
                mx = _median(bx, n) if n >= MIN_POINTS else 0.0
                my = _median(by, n) if n >= MIN_POINTS else 0.0
                shift = np.hypot(mx, my)
                if MIN_SHIFT <= shift <= MAX_SHIFT:  # into the robot frame, per second
                    vx, vy = (c * mx + s * my) * rate, (c * my - s * mx) * rate
                    for u in range(length):
                        if len(out):
                            out[g, run[u], 0], out[g, run[u], 1] = vx, vy
                        else:
                            moved[g, run[u]] = True
                length = n = 0
            if t == p or not r[g, j] < hit_below:
                continue
            run[length] = j
            length += 1
            if matched[j]:
                bx[n], by[n] = dx[j], dy[j]
                n += 1
        qx[row], qy[row], qpose[row] = x, y, pose[g]


@njit(cache=True, nogil=True)
def window_edge(step: float, circle: int, w: int) -> float:
    """The least angle (rad) between a bearing and the rays more than ``w`` rays from its nearest
    one, of ``circle`` rays ``step`` apart round a turn whose last step, to the first ray, may be
    short (a scan that does not divide the turn): ``w + 1/2`` steps less that shortfall; 0 where
    the window would not do (too few rays, or its edge a right angle off or more)."""
    edge = (w + 0.5) * step - abs(circle * step - 2 * np.pi)
    return edge if circle > 2 * w + 1 and 0 < edge < np.pi / 2 else 0.0


@njit(cache=True, nogil=True)
def _nearest_ray(
    ux: float, uy: float, ray_c: np.ndarray, ray_s: np.ndarray, start: int, try_it: bool
) -> int:
    """The ray (of unit directions ``ray_c``, ``ray_s``, in angle order round a full turn)
    nearest the bearing of ``(ux, uy)``, found by walking at most 8 rays from ``start``; -1 if
    not ``try_it``, if ``start`` is more than a right angle off or the walk does not arrive."""
    n = len(ray_c)
    if not try_it or ray_c[start] * ux + ray_s[start] * uy <= 0:
        return -1
    i = start
    side = ray_c[i] * uy - ray_s[i] * ux  # > 0: the bearing lies beyond ray i (counter-clockwise)
    way = 1 if side >= 0 else -1
    for _ in range(8):
        k = i + way
        k = k - n if k >= n else (k + n if k < 0 else k)
        beside = ray_c[k] * uy - ray_s[k] * ux
        if (beside < 0) == (way > 0):  # the bearing lies between rays i and k
            return i if abs(side) <= abs(beside) else k
        i, side = k, beside
    return -1


@njit(cache=True, nogil=True)
def _median(a: np.ndarray, n: int) -> float:
    """``np.median(a[:n])`` for ``n`` >= 1 values without NaN, reordering ``a[:n]`` in place (no
    copy): a selection of the middle value by partitions without branches on the data (below
    the pivot, then equal to it: many equal values stay linear), and for even ``n`` the largest
    value below it. Twice as fast as Hoare's partitions, whose branches a CPU mispredicts."""
    half = n // 2
    low, high = 0, n  # a[half] lies in a[low:high]; smaller values before, larger after
    while high - low > 1:
        x, y, z = a[low], a[(low + high) // 2], a[high - 1]
        pivot = max(min(x, y), min(max(x, y), z))  # the median of three
        less = _partition(a, low, high, pivot, False)
        if half < less:
            high = less
            continue
        low = _partition(a, less, high, pivot, True)  # past the values equal to the pivot
        if half < low:  # a[half] is one of them
            break
    value = a[half]
    if n % 2:
        return value
    below = a[0]
    for t in range(1, half):
        below = max(below, a[t])
    return (below + value) / 2


@njit(cache=True, nogil=True)
def _partition(a: np.ndarray, low: int, high: int, pivot: float, equal: bool) -> int:
    """Move the values of ``a[low:high]`` below ``pivot`` (or, with ``equal``, not above it) to
    its front, with no branch on the data (Lomuto's scheme, swapping every value); where they
    end."""
    s = low
    for i in range(low, high):
        v = a[i]
        a[i] = a[s]
        a[s] = v
        s += v <= pivot if equal else v < pivot
    return s
