"""Static circles and occupancy grids against brute-force references (exact geometry in float64,
one shape and one ray at a time)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim import lidar
from sim.geometry import StaticGeometry
from sim.occupancy_grid import NEAR, OccupancyGrid
from sim.scenario import parse_scenario


def _ray_box(px, py, dx, dy, x0, y0, x1, y1):
    """Entry distance of a ray into a closed box (0 from inside; inf: a miss), slab method."""
    lo, hi = 0.0, math.inf
    for p, d, a, b in ((px, dx, x0, x1), (py, dy, y0, y1)):
        if abs(d) < 1e-15:
            if not a <= p <= b:
                return math.inf
            continue
        t0, t1 = (a - p) / d, (b - p) / d
        lo, hi = max(lo, min(t0, t1)), min(hi, max(t0, t1))
    return lo if lo <= hi else math.inf


def _ray_circle(px, py, dx, dy, cx, cy, r):
    """First distance >= 0 at which a ray meets a closed disc (0 from inside; inf: a miss)."""
    qx, qy = px - cx, py - cy
    c = qx * qx + qy * qy - r * r
    if c <= 0:
        return 0.0
    b = qx * dx + qy * dy
    disc = b * b - c
    if disc < 0 or b > 0:
        return math.inf
    return -b - math.sqrt(disc)


def _exit_box(px, py, dx, dy, x0, y0, x1, y1):
    """Distance from a point inside a box to where a ray leaves it."""
    tx = (x1 - px) / dx if dx > 1e-15 else (x0 - px) / dx if dx < -1e-15 else math.inf
    ty = (y1 - py) / dy if dy > 1e-15 else (y0 - py) / dy if dy < -1e-15 else math.inf
    return min(tx, ty)


def _squares(grid: OccupancyGrid):
    (x0, y0), res = grid.origin, grid.resolution
    for i, j in np.argwhere(grid.occupied):
        yield x0 + j * res, y0 + i * res, x0 + (j + 1) * res, y0 + (i + 1) * res


def _random_grid(rng, shape=(40, 60), density=0.08, res=0.05, origin=(-1.3, 0.7)):
    occupied = rng.random(shape) < density
    occupied[10:12, 5:40] = True  # a wall
    return OccupancyGrid(occupied, res, origin)


def test_ray_circle_hits_match_a_brute_force_reference():
    rng = np.random.default_rng(0)
    circles = np.column_stack([rng.uniform(0.5, 4.5, 25), rng.uniform(0.5, 2.5, 25),
                               rng.uniform(0.05, 0.3, 25)])  # fmt: skip
    geo = StaticGeometry((0, 0, 5, 3), circles=circles)
    origins = np.column_stack([rng.uniform(0.2, 4.8, 200), rng.uniform(0.2, 2.8, 200)])
    headings = rng.uniform(-np.pi, np.pi, 200)
    got = lidar.scan(origins, headings, 24, geo, range_max=3.5)  # paired beams: both kernels' rays
    angles = headings[:, None] + lidar.beam_angles(24)[None]
    for w in range(len(origins)):
        for k in range(24):
            dx, dy = math.cos(angles[w, k]), math.sin(angles[w, k])
            px, py = origins[w]
            hit = min(_ray_circle(px, py, dx, dy, *c) for c in circles)
            want = min(hit, _exit_box(px, py, dx, dy, 0, 0, 5, 3), 3.5)
            assert got[w, k] == pytest.approx(want, abs=2e-5), (w, k)


def test_grid_rays_match_a_brute_force_reference_over_every_square():
    rng = np.random.default_rng(1)
    grid = _random_grid(rng)
    x0, y0, x1, y1 = grid.bounds
    geo = StaticGeometry((x0, y0, x1, y1), grid=grid)
    squares = list(_squares(grid))
    origins = np.column_stack([rng.uniform(x0, x1, 150), rng.uniform(y0, y1, 150)])
    angles = rng.uniform(-np.pi, np.pi, (150, 7))
    angles[:, 0] = 0.0  # along the grid's lines: the DDA's ties
    angles[:, 1] = np.pi / 2
    angles[:, 2] = np.pi / 4
    got = lidar.cast(origins, angles, geo, range_max=3.5)
    for w, (px, py) in enumerate(origins):
        for k, a in enumerate(angles[w]):
            dx, dy = math.cos(a), math.sin(a)
            hit = min(_ray_box(px, py, dx, dy, *sq) for sq in squares)
            want = min(hit, _exit_box(px, py, dx, dy, x0, y0, x1, y1), 3.5)
            assert got[w, k] == pytest.approx(want, abs=2e-5), (w, k, px, py, a)


def test_grid_clearance_is_exact_below_near_and_a_lower_bound_beyond():
    rng = np.random.default_rng(2)
    grid = _random_grid(rng, density=0.01)
    x0, y0, x1, y1 = grid.bounds
    geo = StaticGeometry((x0 - 5, y0 - 5, x1 + 5, y1 + 5), grid=grid)  # arena walls far away
    squares = np.array(list(_squares(grid)))
    x = np.concatenate([rng.uniform(x0 - 0.3, x1 + 0.3, 3000), [x0 + 0.6 * (x1 - x0)]])
    y = np.concatenate([rng.uniform(y0 - 0.3, y1 + 0.3, 3000), [y0 + 0.2]])
    got = geo.clearance(x, y)
    px, py = x[:, None], y[:, None]
    gx = np.maximum(np.maximum(squares[None, :, 0] - px, px - squares[None, :, 2]), 0)
    gy = np.maximum(np.maximum(squares[None, :, 1] - py, py - squares[None, :, 3]), 0)
    want = np.hypot(gx, gy).min(axis=1)
    exact = want < NEAR
    assert exact.sum() > 2000 and (~exact).sum() > 10  # both regimes are tested
    np.testing.assert_allclose(got[exact], want[exact], atol=1e-9)
    assert (got[~exact] >= NEAR - 1e-12).all() and (got[~exact] <= want[~exact] + 1e-9).all()
    assert (got[want == 0] == 0).all()


def test_circle_clearance_and_a_disc_inside_reads_zero():
    geo = StaticGeometry((0, 0, 5, 3), circles=[[2.0, 1.0, 0.3]])
    np.testing.assert_allclose(geo.clearance([2.0, 2.5, 2.0], [1.0, 1.0, 2.0]), [0.0, 0.2, 0.7])
    ranges = lidar.cast(np.array([[2.0, 1.0], [1.0, 1.0]]), np.zeros((2, 1)), geo, range_max=3.5)
    assert ranges[0, 0] == 0.0 and ranges[1, 0] == pytest.approx(0.7, abs=1e-6)


def _rasterise(geometry: StaticGeometry, res: float, origin, shape) -> np.ndarray:
    """Occupied cells of a scenario's obstacles: the cell's centre inside one (rows from the
    bottom)."""
    h, w = shape
    cy, cx = origin[1] + (np.arange(h) + 0.5) * res, origin[0] + (np.arange(w) + 0.5) * res
    inner = StaticGeometry((-np.inf, -np.inf, np.inf, np.inf), geometry.boxes, geometry.polygons,
                           (), geometry.circles)  # fmt: skip
    return inner.clearance(cx[None, :], cy[:, None]) == 0


def test_a_scenario_drawn_as_a_grid_senses_and_collides_as_its_shapes(tmp_path):
    """A world of boxes, a polygon and circles, and the same world as a 1 cm occupancy grid:
    the LiDAR and the clearance agree to within about a cell."""
    from PIL import Image

    shapes = {
        "arena": {"width": 3.0, "height": 2.0, "origin": [-1.0, 0.5]},
        "start": [-0.6, 0.9],
        "goal": [1.6, 2.1],
        "static": [
            {"type": "rect", "min": [0.0, 0.6], "max": [0.4, 1.6]},
            {"type": "polygon", "points": [[0.8, 1.8], [1.3, 1.8], [1.05, 2.3]]},
            {"type": "circle", "center": [1.3, 1.0], "radius": 0.2},
        ],
    }
    vector = parse_scenario(shapes, str(tmp_path / "vector.yaml"))
    res = 0.01
    occupied = _rasterise(vector.geometry, res, (-1.0, 0.5), (200, 300))
    Image.fromarray(np.where(occupied[::-1], 0, 255).astype(np.uint8)).save(tmp_path / "g.png")
    as_grid = {**shapes, "static": [{"type": "grid", "image": "g.png", "resolution": res}]}
    raster = parse_scenario(as_grid, str(tmp_path / "grid.yaml"))
    assert raster.geometry.grid is not None and raster.geometry.grid.origin == (-1.0, 0.5)
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(-1, 2, 400), rng.uniform(0.5, 2.5, 400)])
    a = vector.geometry.clearance(pts[:, 0], pts[:, 1])
    b = raster.geometry.clearance(pts[:, 0], pts[:, 1])
    near = a < NEAR
    assert np.abs(a[near] - b[near]).max() < 1.5 * res * math.sqrt(2)
    heading = rng.uniform(-np.pi, np.pi, 400)
    ra = lidar.scan(pts, heading, 24, vector.geometry, range_max=3.5)
    rb = lidar.scan(pts, heading, 24, raster.geometry, range_max=3.5)
    inside = a[:, None].repeat(24, 1) > 0
    err = np.abs(ra - rb)[inside]
    # a ray that grazes an obstacle may hit or miss the cells of its outline: rarely
    assert np.quantile(err, 0.99) < 2 * res and (err > 2 * res).mean() < 0.005
    assert raster.is_reachable(np.array([1.6]), np.array([0.7]))[0]


def test_pairs_are_validated_each_and_worlds_cycle_over_them():
    from navdoe.errors import InputError
    from sim.config import EnvConfig
    from sim.world import Worlds


    data = {
        "arena": {"width": 4.0, "height": 2.0},
        "pairs": [
            {"start": [0.5, 0.5], "goal": [3.5, 1.5]},
            {"start": [3.5, 0.5, 1.0], "goal": [0.5, 1.5]},
            {"start": [2.0, 1.0], "goal": [2.5, 1.0]},
        ],
        "static": [{"type": "circle", "center": [2.0, 0.3], "radius": 0.15}],
    }
    sc = parse_scenario(data)
    assert sc.pair_count == 3 and sc.starts[1, 2] == 1.0
    assert sc.starts[0, 2] == pytest.approx(math.atan2(1.0, 3.0))
    worlds = Worlds(sc, 7, EnvConfig(random_start=False), seed=0)
    worlds.reset()
    np.testing.assert_array_equal(worlds.pair, [0, 1, 2, 0, 1, 2, 0])
    np.testing.assert_allclose(worlds.robot_pose[:3, :2], sc.starts[:, :2])
    np.testing.assert_allclose(worlds.goals, sc.goals[worlds.pair])
    bad = {**data, "pairs": [*data["pairs"], {"start": [2.0, 0.3], "goal": [1.0, 1.0]}]}
    with pytest.raises(InputError) as err:
        parse_scenario(bad, "pairs.yaml")
    assert err.value.key == "pairs[3].start"
    with pytest.raises(InputError, match="either start and goal, or pairs"):
        parse_scenario({**data, "start": [1.0, 1.0]}, "pairs.yaml")


def test_many_circles_are_looked_up_by_cell_exactly_below_near():
    """300 circles: the indexed clearance equals the brute-force one below NEAR and is a lower
    bound of at least NEAR beyond."""
    from sim.geometry import INDEXED_CIRCLES

    rng = np.random.default_rng(5)
    circles = np.column_stack([rng.uniform(0, 4.5, 300), rng.uniform(0, 14, 300),
                               rng.uniform(0.04, 0.1, 300)])  # fmt: skip
    assert len(circles) > INDEXED_CIRCLES
    geo = StaticGeometry((-0.5, -0.5, 5.0, 14.5), circles=circles)
    x, y = rng.uniform(-0.5, 5.0, 5000), rng.uniform(-0.5, 14.5, 5000)
    got = geo.clearance(x, y)
    d = np.hypot(x[:, None] - circles[None, :, 0], y[:, None] - circles[None, :, 1])
    want = np.minimum(np.maximum(d - circles[None, :, 2], 0).min(axis=1),
                      np.minimum.reduce([x + 0.5, y + 0.5, 5.0 - x, 14.5 - y]))  # fmt: skip
    exact = want < NEAR
    np.testing.assert_allclose(got[exact], want[exact], atol=1e-12)
    assert ((got[~exact] >= NEAR - 1e-12) & (got[~exact] <= want[~exact] + 1e-12)).all()
