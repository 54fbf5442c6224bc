"""The simulated LiDAR and its noise: the numba kernels against the numpy baseline.

    .venv/bin/python bench/bench_scan.py                      # N = 1000 worlds, 24 and 360 beams
    .venv/bin/python bench/bench_scan.py --worlds 300 --scenarios E2-4

An evaluation under the map planner takes a dense scan (360 samples, the shield's and the map's)
of every world at every step, beside the policy's 24 beams, each with Gaussian range noise from
the per-world streams. For every scenario and beam count this casts the same random scans (robots
anywhere in the arena, discs near them) with ``sim.lidar.scan`` (a numba kernel per kind of shape)
and with :func:`numpy_scan` (the code before it: whole-array numpy passes over shapes x beams x
worlds), and draws the noise with ``sim.streams.normal`` (one numba pass) and with
:func:`numpy_normal` (the numpy code before it). The results must be identical (it raises
otherwise); it prints the best of five timings of each and their ratio.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from sim import lidar, streams
from sim.geometry import StaticGeometry
from sim.scenario import load_scenario

F32 = np.float32
U64 = np.uint64


POLYGON_ARENA = StaticGeometry(  # no shipped scenario has segments: a polygon and a wall
    (0.0, 0.0, 4.0, 3.0),
    boxes=[(0.6, 0.4, 1.0, 1.2)],
    polygons=[np.array([(1.6, 1.6), (2.2, 1.5), (1.9, 2.3)])],
    walls=[np.array([(3.0, 0.5), (3.0, 2.5), (3.5, 2.8)])],
)


def numpy_normal(root: np.ndarray, count: int) -> np.ndarray:
    """``sim.streams.normal`` as numpy passes: the baseline."""
    golden = U64(0x9E3779B97F4A7C15)
    bits = streams._mix(root[None, :] ^ (np.arange(1, count + 1, dtype=U64)[:, None] * golden))
    u1 = ((bits >> U64(32)).astype(np.float64) + 0.5) * 2.0**-32
    u2 = (bits & U64(0xFFFFFFFF)).astype(np.float64) * 2.0**-32
    return (np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)).astype(np.float32)


class Workspace:
    """Scratch arrays reused from call to call (each grows to the largest size asked for)."""

    def __init__(self) -> None:
        self._flat: dict[str, np.ndarray] = {}
        self._views: dict[tuple[str, tuple[int, ...]], np.ndarray] = {}

    def __call__(self, name: str, shape: tuple[int, ...]) -> np.ndarray:
        view = self._views.get((name, shape))
        if view is None:
            size = math.prod(shape)
            buf = self._flat.get(name)
            if buf is None or buf.size < size:
                buf = self._flat[name] = np.empty(size, dtype=F32)
                self._views = {k: v for k, v in self._views.items() if k[0] != name}
            view = self._views[(name, shape)] = buf[:size].reshape(shape)
        return view


def numpy_scan(
    origins: np.ndarray,
    headings: np.ndarray,
    n_beams: int,
    geometry: StaticGeometry | None = None,
    centers: np.ndarray | None = None,
    radii: np.ndarray | None = None,
    range_max: float = np.inf,
    work: Workspace | None = None,
) -> np.ndarray:
    """``sim.lidar.scan`` as numpy arrays (shapes, beams, worlds): the baseline."""
    heading = np.asarray(headings, dtype=F32)
    paired = n_beams % 2 == 0
    h = n_beams // 2 if paired else n_beams
    angles = heading[None, :] + lidar.beam_angles(n_beams)[:h, None].astype(F32)  # (h, N)
    return _run(origins, angles, paired, geometry, centers, radii, range_max, work)


def _run(origins, angles, paired, geometry, centers, radii, range_max, work) -> np.ndarray:
    """Cast the rays along ``angles`` (h, N) (and their opposites if ``paired``): (N, B) view."""
    work = work if work is not None else Workspace()
    origins = np.asarray(origins, dtype=F32)
    ox, oy = np.ascontiguousarray(origins[:, 0]), np.ascontiguousarray(origins[:, 1])
    h, n = angles.shape
    out = np.full((2 * h if paired else h, n), range_max, dtype=F32)
    fwd, bwd = (out[:h], out[h:]) if paired else (out, None)
    dx, dy = np.cos(angles, out=work("dx", (h, n))), np.sin(angles, out=work("dy", (h, n)))
    red = work("red", (h, n))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if geometry is not None:
            ix, iy = (
                np.reciprocal(dx, out=work("ix", (h, n))),
                np.reciprocal(dy, out=work("iy", (h, n))),
            )
            _arena(fwd, bwd, ox, oy, ix, iy, geometry.bounds.astype(F32), work)
            if len(geometry.boxes):
                _boxes(fwd, bwd, ox, oy, ix, iy, geometry.boxes.astype(F32), red, work)
            if len(geometry.segments):
                _segments(fwd, bwd, ox, oy, dx, dy, geometry.segments.astype(F32), red)
        if centers is not None and np.shape(centers)[1]:
            centers = np.asarray(centers, dtype=F32)
            cx = np.ascontiguousarray(centers[:, :, 0].T) - ox  # (M, N)
            cy = np.ascontiguousarray(centers[:, :, 1].T) - oy
            _circles(fwd, bwd, cx, cy, dx, dy, np.asarray(radii, dtype=F32), red, work)
        np.maximum(out, 0, out=out)
    return out.T


def _merge_backward(bwd: np.ndarray, neg_min: np.ndarray) -> None:
    """``bwd = fmin(bwd, -neg_min)`` where ``neg_min`` holds minus the nearest backward hit."""
    np.negative(neg_min, out=neg_min)
    np.fmin(bwd, neg_min, out=bwd)


def _arena(fwd, bwd, ox, oy, ix, iy, bounds, work) -> None:
    """Exit distance from the arena rectangle (the origin is inside): its far slab planes.

    Along ``-d`` the slab distances change sign, so the far planes are the near ones negated.
    """
    xmin, ymin, xmax, ymax = bounds
    shape = ix.shape
    tx1 = np.multiply(xmin - ox, ix, out=work("a1", shape))
    tx2 = np.multiply(xmax - ox, ix, out=work("a2", shape))
    ty1 = np.multiply(ymin - oy, iy, out=work("a3", shape))
    ty2 = np.multiply(ymax - oy, iy, out=work("a4", shape))
    far = np.minimum(
        np.maximum(tx1, tx2, out=work("a5", shape)),
        np.maximum(ty1, ty2, out=work("a6", shape)),
        out=work("a5", shape),
    )
    np.fmin(fwd, far, out=fwd)
    if bwd is not None:
        near = np.maximum(np.minimum(tx1, tx2, out=tx1), np.minimum(ty1, ty2, out=ty1), out=tx1)
        _merge_backward(bwd, near)


def _boxes(fwd, bwd, ox, oy, ix, iy, boxes, red, work) -> None:
    """Entry distance into axis-aligned boxes (slab method), (K, h, N) at once.

    ``near``/``far`` are the parameters where the line enters/leaves the box. Forward the hit
    is at ``max(near, 0)`` if that is ``<= far``; backward (``-d``) the parameters are negated
    and swapped, so the hit is at ``-min(far, 0)`` if ``near <= min(far, 0)``. The test yields
    1.0 or 0.0, and dividing by it turns a miss into inf or NaN.
    """
    shape = (len(boxes),) + ix.shape
    t1 = np.multiply((boxes[:, 0, None] - ox)[:, None, :], ix, out=work("b1", shape))
    t2 = np.multiply((boxes[:, 2, None] - ox)[:, None, :], ix, out=work("b2", shape))
    t3 = np.multiply((boxes[:, 1, None] - oy)[:, None, :], iy, out=work("b3", shape))
    t4 = np.multiply((boxes[:, 3, None] - oy)[:, None, :], iy, out=work("b4", shape))
    near = np.minimum(t1, t2, out=work("b5", shape))
    np.maximum(near, np.minimum(t3, t4, out=work("b6", shape)), out=near)
    far = np.minimum(np.maximum(t1, t2, out=t1), np.maximum(t3, t4, out=t3), out=t1)
    hit = t3
    dist = np.maximum(near, 0, out=t2)
    np.less_equal(dist, far, out=hit, casting="unsafe")
    np.divide(dist, hit, out=dist)
    np.fmin(fwd, np.fmin.reduce(dist, axis=0, out=red), out=fwd)
    if bwd is not None:
        neg = np.minimum(far, 0, out=t4)
        np.less_equal(near, neg, out=hit, casting="unsafe")
        np.divide(neg, hit, out=neg)  # minus the distance, or -inf/NaN for a miss
        _merge_backward(bwd, np.fmax.reduce(neg, axis=0, out=red))


def _segments(fwd, bwd, ox, oy, dx, dy, segs, red) -> None:
    """Ray-segment intersections: ``o + t d = p + u e``, a hit for ``0 <= u <= 1`` and ``t >= 0``.

    Along ``-d``, ``u`` is the same and ``t`` changes sign.
    """
    ex = (segs[:, 2] - segs[:, 0])[:, None, None]
    ey = (segs[:, 3] - segs[:, 1])[:, None, None]
    qx = (segs[:, 0, None] - ox)[:, None, :]
    qy = (segs[:, 1, None] - oy)[:, None, :]
    denom = dx * ey - dy * ex
    t = (qx * ey - qy * ex) / denom
    u = (qx * dy - qy * dx) / denom
    inside = u * (1 - u)  # >= 0 exactly where 0 <= u <= 1
    # t + 0 * sqrt(min(inside, t)) is t for a hit and NaN for a miss
    np.fmin(fwd, np.fmin.reduce(t + 0 * np.sqrt(np.minimum(inside, t)), axis=0, out=red), out=fwd)
    if bwd is not None:
        hits = t + 0 * np.sqrt(np.minimum(inside, -t))
        _merge_backward(bwd, np.fmax.reduce(hits, axis=0, out=red))


def _circles(fwd, bwd, cx, cy, dx, dy, radii, red, work) -> None:
    """Ray-disc intersections, first root ``t = b - sqrt(b^2 - (|c|^2 - r^2))`` with ``b = c . d``.

    ``b |b|`` stands in for ``b^2`` so that discs behind the origin (b < 0) give NaN. Along
    ``-d``, ``b`` changes sign: ``t' = -(b + sqrt(-b |b| - (|c|^2 - r^2)))``.
    """
    shape = (cx.shape[0],) + dx.shape
    cc = (cx * cx + cy * cy - (radii * radii)[:, None])[:, None, :]
    b = np.multiply(cx[:, None, :], dx, out=work("c1", shape))
    b += np.multiply(cy[:, None, :], dy, out=work("c2", shape))
    q = np.abs(b, out=work("c2", shape))
    q *= b
    t = np.subtract(q, cc, out=work("c3", shape))
    np.sqrt(t, out=t)
    np.subtract(b, t, out=t)
    np.fmin(fwd, np.fmin.reduce(t, axis=0, out=red), out=fwd)
    if bwd is not None:
        np.subtract(-cc, q, out=t)
        np.sqrt(t, out=t)
        t += b
        _merge_backward(bwd, np.fmax.reduce(t, axis=0, out=red))


def _best(fn, *args, rounds: int = 5, calls: int = 10) -> float:
    """Best of ``rounds`` mean times of ``calls`` calls of ``fn(*args)`` (ms)."""
    fn(*args)
    best = math.inf
    for _ in range(rounds):
        start = time.perf_counter()
        for _ in range(calls):
            fn(*args)
        best = min(best, (time.perf_counter() - start) / calls * 1e3)
    return best


def _scene(geometry: StaticGeometry, n: int, discs: int, rng: np.random.Generator):
    xmin, ymin, xmax, ymax = geometry.bounds
    origins = np.stack([rng.uniform(xmin, xmax, n), rng.uniform(ymin, ymax, n)], axis=1)
    centers = origins[:, None, :] + rng.normal(0.0, 1.0, (n, discs, 2))
    return origins, rng.uniform(-np.pi, np.pi, n), centers, rng.uniform(0.1, 0.3, discs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=["test", "E1-1", "E2-4"])
    parser.add_argument("--worlds", type=int, default=1000)
    parser.add_argument("--beams", type=int, nargs="+", default=[24, 360])
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    print(f"N = {args.worlds} worlds; best of 5 x 10 calls\n")
    print("| scenario | beams | numpy scan (baseline) | numba scan | ratio |")
    print("|---|---:|---:|---:|---:|")
    arenas = [(name, load_scenario(name).geometry) for name in args.scenarios]
    arenas.append(("polygon and wall", POLYGON_ARENA))
    for name, g in arenas:
        for beams in args.beams:
            origins, headings, centers, radii = _scene(g, args.worlds, 3, rng)
            work = Workspace()
            run = (origins, headings, beams, g, centers, radii, 3.5)
            if not np.array_equal(numpy_scan(*run, work), lidar.scan(*run)):
                raise AssertionError(f"{name}, {beams} beams: the scans differ")
            old, new = _best(numpy_scan, *run, work), _best(lidar.scan, *run)
            print(f"| {name} | {beams} | {old:.2f} ms | {new:.2f} ms | x{old / new:.1f} |")
    print("\n| noise | numpy (baseline) | numba | ratio |")
    print("|---|---:|---:|---:|")
    keys = streams.world_keys(0, args.worlds)
    root = streams.counters(keys, np.zeros(args.worlds, U64), streams.DENSE_NOISE, 7)
    for beams in args.beams:
        if not np.array_equal(numpy_normal(root, beams), streams.normal(root, beams)):
            raise AssertionError(f"{beams} beams: the noise differs")
        old, new = _best(numpy_normal, root, beams), _best(streams.normal, root, beams)
        print(f"| {beams} x {args.worlds} | {old:.2f} ms | {new:.2f} ms | x{old / new:.1f} |")
    print("\nscans and noise identical")


if __name__ == "__main__":
    main()
