"""LiDAR ray casting against a brute-force reference (fine ray marching) and hand-computed cases."""

import numpy as np
import pytest

from sim import lidar
from sim.geometry import StaticGeometry

STEP = 2e-4  # m, ray-marching step of the reference


def _scene():
    geometry = StaticGeometry(
        (0.0, 0.0, 4.0, 3.0),
        boxes=[(0.6, 0.4, 1.0, 1.2), (2.5, 2.0, 3.1, 2.3), (3.4, 0.2, 3.6, 1.4)],
        polygons=[np.array([(1.6, 1.6), (2.2, 1.5), (1.9, 2.3)])],
    )
    centers = np.array([(1.5, 0.7), (2.8, 1.2), (0.6, 2.4)])
    radii = np.array([0.15, 0.12, 0.2])
    return geometry, centers, radii


def _march(geometry, centers, radii, origin, angle, range_max):
    """First point along the ray that lies inside a shape, sampled every STEP metres."""
    t = np.arange(0.0, range_max, STEP)
    px, py = origin[0] + t * np.cos(angle), origin[1] + t * np.sin(angle)
    inside = geometry.clearance(px, py) <= 0
    inside |= (np.hypot(px[:, None] - centers[:, 0], py[:, None] - centers[:, 1]) <= radii).any(
        axis=1
    )
    return t[np.argmax(inside)] if inside.any() else range_max


def test_scan_matches_ray_marching():
    geometry, centers, radii = _scene()
    rng = np.random.default_rng(7)
    origins = []
    while len(origins) < 6:
        p = rng.uniform((0.1, 0.1), (3.9, 2.9))
        circle_gap = (np.hypot(*(centers - p).T) - radii).min()
        if geometry.clearance(p[0], p[1]) > 0.05 and circle_gap > 0.05:
            origins.append(p)
    origins = np.array(origins)
    headings = rng.uniform(-np.pi, np.pi, len(origins))
    n_beams, range_max = 24, 3.5
    got = lidar.scan(
        origins,
        headings,
        n_beams,
        geometry,
        np.broadcast_to(centers, (len(origins), 3, 2)),
        radii,
        range_max,
    )
    assert got.shape == (len(origins), n_beams) and got.dtype == np.float32
    for i, origin in enumerate(origins):
        for k in range(n_beams):
            ref = _march(
                geometry, centers, radii, origin, headings[i] + 2 * np.pi * k / n_beams, range_max
            )
            # the true hit lies in (ref - STEP, ref]; float32 adds ~1e-5
            assert ref - STEP - 1e-4 <= got[i, k] <= ref + 1e-4, (i, k, got[i, k], ref)


def test_paired_scan_equals_generic_cast_and_odd_beam_counts():
    geometry, centers, radii = _scene()
    origins = np.array([(0.3, 0.3), (2.0, 0.9), (3.8, 2.7)])
    headings = np.array([0.3, -2.0, 3.1])
    centers = np.broadcast_to(centers, (3, 3, 2))
    for n_beams in (24, 7):
        angles = headings[:, None] + lidar.beam_angles(n_beams)[None, :]
        scan = lidar.scan(origins, headings, n_beams, geometry, centers, radii, 3.5)
        cast = lidar.cast(origins, angles, geometry, centers, radii, 3.5)
        np.testing.assert_allclose(scan, cast, atol=2e-5)


def test_hand_computed_ranges():
    # robot at (1, 0.5) in a 2 x 2 arena, four beams: east, north, west, south
    geometry = StaticGeometry((0.0, 0.0, 2.0, 2.0))
    r = lidar.scan(np.array([[1.0, 0.5]]), np.array([0.0]), 4, geometry, range_max=3.5)
    np.testing.assert_allclose(r[0], [1.0, 1.5, 1.0, 0.5], atol=1e-6)
    # a box 0.7 m east, a disc of radius 0.25 centred 1.0 m north
    geometry = StaticGeometry((0.0, 0.0, 4.0, 4.0), boxes=[(1.7, 0.0, 2.0, 1.0)])
    centers = np.array([[[1.0, 1.5]]])
    r = lidar.scan(
        np.array([[1.0, 0.5]]),
        np.array([0.0]),
        4,
        geometry,
        centers,
        np.array([0.25]),
        range_max=3.5,
    )
    np.testing.assert_allclose(r[0], [0.7, 0.75, 1.0, 0.5], atol=1e-6)


def test_beams_without_returns_read_range_max():
    geometry = StaticGeometry((0.0, 0.0, 10.0, 10.0))
    r = lidar.scan(np.array([[5.0, 5.0]]), np.array([0.4]), 12, geometry, range_max=3.5)
    assert (r == np.float32(3.5)).all()


def test_behind_and_sideways_shapes_are_not_hit():
    # a box and a disc behind the robot (facing +x): the forward beam sees only the arena wall
    geometry = StaticGeometry((0.0, 0.0, 6.0, 2.0), boxes=[(0.2, 0.8, 0.6, 1.2)])
    centers = np.array([[[0.5, 1.6]]])
    r = lidar.cast(
        np.array([[1.0, 1.0]]),
        np.array([[0.0]]),
        geometry,
        centers,
        np.array([0.1]),
        range_max=10.0,
    )
    assert r[0, 0] == pytest.approx(5.0, abs=1e-6)


def test_thin_walls_and_polygons_equal_the_box_they_outline():
    box = (1.0, 1.0, 2.0, 1.5)
    outline = np.array([(1.0, 1.0), (2.0, 1.0), (2.0, 1.5), (1.0, 1.5), (1.0, 1.0)])
    shapes = [
        StaticGeometry((0, 0, 3, 3), boxes=[box]),
        StaticGeometry((0, 0, 3, 3), polygons=[outline[:-1]]),
        StaticGeometry((0, 0, 3, 3), walls=[outline]),
    ]
    origins = np.array([(0.4, 0.3), (2.6, 2.5), (1.5, 0.4), (0.3, 2.8)])
    headings = np.array([0.1, 2.5, 1.2, -0.9])
    scans = [lidar.scan(origins, headings, 36, g, range_max=3.5) for g in shapes]
    np.testing.assert_allclose(scans[1], scans[0], atol=2e-5)
    np.testing.assert_allclose(scans[2], scans[0], atol=2e-5)


def test_origin_inside_a_shape_reads_zero():
    geometry = StaticGeometry((0.0, 0.0, 4.0, 4.0), boxes=[(1.0, 1.0, 2.0, 2.0)])
    r = lidar.scan(np.array([[1.5, 1.5]]), np.array([0.0]), 8, geometry, range_max=3.5)
    assert (r == 0).all()


def test_a_ray_parallel_to_a_wall_passes_it_without_error():
    """A ray parallel to a thin wall (the denominator exactly 0) misses it; one across it hits
    it (numba's default error model raised ZeroDivisionError here)."""
    geo = StaticGeometry((0, 0, 5, 3), walls=[np.array([[1.0, 1.0], [2.0, 1.0]])])
    origins = np.array([[0.5, 0.5], [1.5, 0.5]])
    angles = np.array([[0.0], [np.pi / 2]])
    got = lidar.cast(origins, angles, geo, range_max=3.5)
    np.testing.assert_allclose(got[:, 0], [3.5, 0.5], atol=1e-6)
