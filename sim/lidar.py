"""Exact 2-D ray casting for a 360-degree LiDAR, batched over worlds, beams and shapes.

How it is fast:

- Each kind of shape (the arena's walls, boxes, segments, static and moving discs) is one numba
  kernel whose innermost loop runs over the worlds of one beam, along contiguous memory, so LLVM
  vectorises it; every ray keeps its nearest hit in place, with no intermediate arrays.
- An occupancy grid (a map read from a file) is walked ray by ray, cast last so that each walk
  stops at the nearest hit of the other shapes (:func:`grid_rays`).
- A LiDAR with an even number of beams has beam ``k + n/2`` opposite beam ``k``: one pass over
  the *lines* through the sensor gives both rays, from the same products (:func:`scan`).
- All arithmetic is float32: ranges are good to about 1e-5 m.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numba.extending import register_jitable

from sim.geometry import StaticGeometry

F32 = np.float32
_ZERO, _ONE = F32(0.0), F32(1.0)
CROSS = 1e-9  # cells a grid walk steps past a cell boundary (a hit reads that much farther)


def beam_angles(n_beams: int) -> np.ndarray:
    """Beam directions in the robot frame (rad): ``n_beams`` evenly spaced counterclockwise,
    the first straight ahead."""
    return np.arange(n_beams) * (2.0 * np.pi / n_beams)


def scan(
    origins: np.ndarray,
    headings: np.ndarray,
    n_beams: int,
    geometry: StaticGeometry | None = None,
    centers: np.ndarray | None = None,
    radii: np.ndarray | None = None,
    range_max: float = np.inf,
) -> np.ndarray:
    """A LiDAR scan: beam ``k`` of world ``i`` points at ``headings[i] + 2 pi k / n_beams``.

    Same arguments and result as :func:`cast`, with the beam directions given by the robots'
    headings (N,); an even ``n_beams`` casts each pair of opposite beams in one pass.
    """
    heading = np.asarray(headings, dtype=F32)
    paired = n_beams % 2 == 0
    h = n_beams // 2 if paired else n_beams
    angles = heading[None, :] + beam_angles(n_beams)[:h, None].astype(F32)  # (h, N)
    return _run(origins, angles, paired, geometry, centers, radii, range_max)


def cast(
    origins: np.ndarray,
    angles: np.ndarray,
    geometry: StaticGeometry | None = None,
    centers: np.ndarray | None = None,
    radii: np.ndarray | None = None,
    range_max: float = np.inf,
) -> np.ndarray:
    """Distance along each ray to the first surface hit, ``range_max`` where nothing is hit.

    Args:
        origins: (N, 2) ray origins, one per world (the LiDAR position).
        angles: (N, B) world-frame ray directions (rad).
        geometry: static arena walls, boxes, polygons, walls, circles and occupancy grid
            (shared by all worlds).
        centers: (N, M, 2) centres of moving discs, per world; ``radii``: (M,) their radii.
        range_max: the sensor range (m).

    Returns:
        (N, B) float32 distances in ``[0, range_max]`` (an origin inside a shape reads 0).
    """
    angles = np.asarray(angles, dtype=F32).T  # (B, N)
    return _run(origins, angles, False, geometry, centers, radii, range_max)


def _run(origins, angles, paired, geometry, centers, radii, range_max) -> np.ndarray:
    """Cast the rays along ``angles`` (h, N) (and their opposites if ``paired``): (N, B) view."""
    origins64 = np.ascontiguousarray(origins, dtype=np.float64)
    origins = np.asarray(origins, dtype=F32)
    ox, oy = np.ascontiguousarray(origins[:, 0]), np.ascontiguousarray(origins[:, 1])
    h, n = angles.shape
    out = np.full((2 * h if paired else h, n), range_max, dtype=F32)
    # the opposite rays of an unpaired cast go to scratch that is dropped
    fwd, bwd = (out[:h], out[h:]) if paired else (out, np.empty_like(out))
    dx, dy = np.cos(angles), np.sin(angles)
    grid = None
    if geometry is not None:
        bounds, boxes, segments, circles, *grid = geometry.lidar_arrays()
        with np.errstate(divide="ignore"):
            ix, iy = np.reciprocal(dx), np.reciprocal(dy)
        _arena(fwd, bwd, ox, oy, ix, iy, bounds)
        _boxes(fwd, bwd, ox, oy, ix, iy, boxes)
        _segments(fwd, bwd, ox, oy, dx, dy, segments)
        if len(circles):
            _static_circles(fwd, bwd, ox, oy, dx, dy, circles)
    if centers is not None and np.shape(centers)[1]:
        centers = np.asarray(centers, dtype=F32)
        cx = np.ascontiguousarray(centers[:, :, 0].T) - ox  # (M, N)
        cy = np.ascontiguousarray(centers[:, :, 1].T) - oy
        _circles(fwd, bwd, cx, cy, dx, dy, np.asarray(radii, dtype=F32))
    if grid is not None and grid[0].shape[0]:
        ox64, oy64 = np.ascontiguousarray(origins64[:, 0]), np.ascontiguousarray(origins64[:, 1])
        _grid(fwd, bwd, paired, ox64, oy64, dx, dy, grid[0], grid[1])
    np.maximum(out, 0, out=out)
    return out.T


@register_jitable
def _slabs(x0, y0, x1, y1, px, py, ix, iy):  # pragma: no cover - numba
    """Line parameters where the line from ``(px, py)`` along the direction whose components'
    reciprocals are ``ix``, ``iy`` enters and leaves the box ``x0 y0 x1 y1`` (the slab method)."""
    t1, t2 = (x0 - px) * ix, (x1 - px) * ix
    t3, t4 = (y0 - py) * iy, (y1 - py) * iy
    return max(min(t1, t2), min(t3, t4)), min(max(t1, t2), max(t3, t4))


@njit(cache=True, nogil=True)
def _arena(fwd, bwd, ox, oy, ix, iy, bounds) -> None:  # pragma: no cover - numba
    """Exit distance from the arena rectangle (the origin is inside): its far slab planes.

    Along ``-d`` the slab distances change sign, so the far planes are the near ones negated.
    """
    xmin, ymin, xmax, ymax = bounds[0], bounds[1], bounds[2], bounds[3]
    h, n = ix.shape
    for k in range(h):
        for j in range(n):
            near, far = _slabs(xmin, ymin, xmax, ymax, ox[j], oy[j], ix[k, j], iy[k, j])
            fwd[k, j] = min(fwd[k, j], far)
            bwd[k, j] = min(bwd[k, j], -near)


@njit(cache=True, nogil=True)
def _boxes(fwd, bwd, ox, oy, ix, iy, boxes) -> None:  # pragma: no cover - numba
    """Entry distance into axis-aligned boxes.

    ``near``/``far`` are the parameters where the line enters/leaves the box. Forward the hit
    is at ``max(near, 0)`` if that is ``<= far``; backward (``-d``) the parameters are negated
    and swapped, so the hit is at ``-min(far, 0)`` if ``near <= min(far, 0)``.
    """
    h, n = ix.shape
    for b in range(boxes.shape[0]):
        x0, y0, x1, y1 = boxes[b, 0], boxes[b, 1], boxes[b, 2], boxes[b, 3]
        for k in range(h):
            for j in range(n):
                near, far = _slabs(x0, y0, x1, y1, ox[j], oy[j], ix[k, j], iy[k, j])
                hit, back = max(near, _ZERO), min(far, _ZERO)
                f, g = fwd[k, j], bwd[k, j]
                fwd[k, j] = hit if hit <= far and hit < f else f
                bwd[k, j] = -back if near <= back and -back < g else g


@njit(cache=True, nogil=True, error_model="numpy")
def _segments(fwd, bwd, ox, oy, dx, dy, segments) -> None:  # pragma: no cover - numba
    """Ray-segment intersections: ``o + t d = p + u e``, a hit for ``0 <= u <= 1`` and ``t >= 0``.

    Along ``-d``, ``u`` is the same and ``t`` changes sign. A ray parallel to the segment
    (``denom`` 0) gives infinite or NaN ``t`` and ``u``, which no test passes (numpy's error
    model: numba's default would raise ZeroDivisionError, as a ray along a turned box's edge
    did in a Gazebo warehouse).
    """
    h, n = dx.shape
    for s in range(segments.shape[0]):
        px, py = segments[s, 0], segments[s, 1]
        ex, ey = segments[s, 2] - px, segments[s, 3] - py
        for k in range(h):
            for j in range(n):
                qx, qy = px - ox[j], py - oy[j]
                denom = dx[k, j] * ey - dy[k, j] * ex
                t = (qx * ey - qy * ex) / denom
                u = (qx * dy[k, j] - qy * dx[k, j]) / denom
                on = u * (_ONE - u) >= _ZERO  # 0 <= u <= 1
                f, g = fwd[k, j], bwd[k, j]
                fwd[k, j] = t if on and _ZERO <= t < f else f
                bwd[k, j] = -t if on and _ZERO <= -t < g else g


@njit(cache=True, nogil=True)
def _static_circles(fwd, bwd, ox, oy, dx, dy, circles) -> None:  # pragma: no cover - numba
    """Ray-disc intersections with discs ``x y r`` shared by every world: :func:`_circles`'
    roots, the centres relative to each world's origin; 0 both ways from inside a disc."""
    h, n = dx.shape
    for m in range(circles.shape[0]):
        px, py, rr = circles[m, 0], circles[m, 1], circles[m, 2] * circles[m, 2]
        for k in range(h):
            for j in range(n):
                cx, cy = px - ox[j], py - oy[j]
                cc = cx * cx + cy * cy - rr
                b = cx * dx[k, j] + cy * dy[k, j]
                q = abs(b) * b
                t, u = b - np.sqrt(q - cc), -(np.sqrt(-cc - q) + b)  # NaN: a miss
                if cc < _ZERO:
                    t, u = _ZERO, _ZERO
                f, g = fwd[k, j], bwd[k, j]
                fwd[k, j] = t if t < f else f
                bwd[k, j] = u if u < g else g


GRID_BATCH = 8  # worlds whose rays walk the grid together (x1.15 over one world's)


@njit(cache=True, nogil=True)
def _grid(fwd, bwd, paired, ox, oy, dx, dy, field, params) -> None:  # pragma: no cover - numba
    """The first occupied cell of the grid along every ray (and its opposite if ``paired``),
    each walk bounded by the nearest hit found so far (float64 origins: maps span tens of
    metres); the rays of ``GRID_BATCH`` worlds walked together (:func:`grid_rays`)."""
    h, n = dx.shape
    per = 2 * h if paired else h
    rays = per * GRID_BATCH
    gx, gy, ddx, ddy = np.empty(rays), np.empty(rays), np.empty(rays), np.empty(rays)
    dist = np.empty(rays)
    scratch, live = np.empty((6, rays)), np.empty(rays, dtype=np.int64)
    x0, y0, res = params[0], params[1], params[2]
    for first in range(0, n, GRID_BATCH):
        last = min(n, first + GRID_BATCH)
        r = 0
        for j in range(first, last):
            for k in range(h):
                gx[r], gy[r] = (ox[j] - x0) / res, (oy[j] - y0) / res
                ddx[r], ddy[r], dist[r] = dx[k, j], dy[k, j], fwd[k, j]
                r += 1
                if paired:
                    gx[r], gy[r] = gx[r - 1], gy[r - 1]
                    ddx[r], ddy[r], dist[r] = -dx[k, j], -dy[k, j], bwd[k, j]
                    r += 1
        grid_rays(gx[:r], gy[:r], ddx[:r], ddy[:r], dist[:r], field, res, scratch, live)
        r = 0
        for j in range(first, last):
            for k in range(h):
                fwd[k, j] = dist[r]
                r += 1
                if paired:
                    bwd[k, j] = dist[r]
                    r += 1


@njit(cache=True, nogil=True)
def grid_rays(
    gx: np.ndarray,
    gy: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    out: np.ndarray,
    field: np.ndarray,
    res: float,
    scratch: np.ndarray,
    live: np.ndarray,
) -> None:  # pragma: no cover - numba
    """For rays from ``(gx[r], gy[r])`` (in cells of the grid, from its lower-left corner) along
    the unit directions ``(dx[r], dy[r])``: ``out[r]`` (m) becomes the distance to the first
    occupied square of the grid (``field`` of ``sim.occupancy_grid.OccupancyGrid``, cells of
    ``res`` m) where that is below ``out[r]`` (0 from inside an occupied square).

    Each step looks up the cell the ray has reached: occupied, a hit; else the ray jumps by the
    cell's bound where that is at least half a cell, or crosses into the next cell. The rays
    are walked in lockstep, one step of each in turn, and a step has no branch but its ends: the
    lookups do not wait for one another, and nothing is mispredicted (x1.6 against a walk of one
    ray at a time with a branch per case). ``scratch`` (6, R) float64 and ``live`` (R,) int64
    are work space for R >= len(dx) rays.
    """
    h, w = field.shape
    ts, ends, ix, iy = scratch[0], scratch[1], scratch[2], scratch[3]
    bx, by = scratch[4], scratch[5]
    m = 0
    for r in range(len(dx)):
        # where the ray is on the grid: the slab method against [0, w] x [0, h]
        t0, t1 = 0.0, out[r] / res
        ok = True
        ix[r] = 1.0 / dx[r] if dx[r] != 0.0 else 1e300
        iy[r] = 1.0 / dy[r] if dy[r] != 0.0 else 1e300
        # the boundary ahead on each axis; along an axis the ray does not move, one never met
        bx[r], by[r] = (1.0 if dx[r] >= 0 else 0.0), (1.0 if dy[r] >= 0 else 0.0)
        if dx[r] != 0.0:
            a, b = -gx[r] * ix[r], (w - gx[r]) * ix[r]
            t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
        elif not 0.0 <= gx[r] <= w:
            ok = False
        if dy[r] != 0.0:
            a, b = -gy[r] * iy[r], (h - gy[r]) * iy[r]
            t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
        elif not 0.0 <= gy[r] <= h:
            ok = False
        if ok and t0 <= t1:
            ts[r], ends[r] = t0, t1
            live[m] = r
            m += 1
    while m:
        k = 0
        for q in range(m):
            r = live[q]
            t = ts[r]
            # int() truncates where floor() rounds down: the same cell once clamped to the grid
            i = min(max(int(gy[r] + t * dy[r]), 0), h - 1)
            j = min(max(int(gx[r] + t * dx[r]), 0), w - 1)
            f = field[i, j]
            if f == 0:
                out[r] = t * res
                continue
            # the next cell boundary, a hair beyond so that the lookup lands in the next cell
            cross = min((j + bx[r] - gx[r]) * ix[r], (i + by[r] - gy[r]) * iy[r]) + CROSS
            step = max(cross, t + CROSS)
            t = step + (t + 0.5 * (f - 1) - step) * np.float64(f >= 2)  # a jump, or the step
            if t >= ends[r]:
                continue
            ts[r] = t
            live[k] = r
            k += 1
        m = k


@njit(cache=True, nogil=True)
def _circles(fwd, bwd, cx, cy, dx, dy, radii) -> None:  # pragma: no cover - numba
    """Ray-disc intersections, first root ``t = b - sqrt(b^2 - (|c|^2 - r^2))`` with ``b = c . d``.

    ``b |b|`` stands in for ``b^2`` so that discs behind the origin (b < 0) give NaN, a miss.
    Along ``-d``, ``b`` changes sign: ``t' = -(b + sqrt(-b |b| - (|c|^2 - r^2)))``.
    """
    h, n = dx.shape
    for m in range(cx.shape[0]):
        rr = radii[m] * radii[m]
        for k in range(h):
            for j in range(n):
                cc = cx[m, j] * cx[m, j] + cy[m, j] * cy[m, j] - rr
                b = cx[m, j] * dx[k, j] + cy[m, j] * dy[k, j]
                q = abs(b) * b
                t, u = b - np.sqrt(q - cc), -(np.sqrt(-cc - q) + b)  # NaN: a miss
                f, g = fwd[k, j], bwd[k, j]
                fwd[k, j] = t if t < f else f
                bwd[k, j] = u if u < g else g
