"""Static geometry of a world: the arena walls, axis-aligned boxes, polygons and thin walls.

Everything is in metres (x right, y up). The arena is the rectangle ``bounds`` that the robot
lives inside; obstacles are the shapes the robot must stay out of. The LiDAR (``sim.lidar``)
and the collision test (``StaticGeometry.clearance``) read the same arrays.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def point_segment_distance(px: np.ndarray, py: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Distance from points ``(px, py)`` (shape (P,)) to segments (S, 4) ``x0 y0 x1 y1``: (S, P)."""
    x0, y0, x1, y1 = (segments[:, i, None] for i in range(4))
    ex, ey = x1 - x0, y1 - y0
    qx, qy = px - x0, py - y0
    length2 = ex * ex + ey * ey
    u = np.clip((qx * ex + qy * ey) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    return np.hypot(qx - u * ex, qy - u * ey)


class StaticGeometry:
    """The static part of a world, as arrays (all float64, read-only).

    Attributes:
        bounds: (4,) ``xmin ymin xmax ymax`` of the arena; its four walls enclose the robot.
        boxes: (K, 4) axis-aligned rectangles ``xmin ymin xmax ymax``.
        polygons: closed polygons, each (P, 2) vertices.
        walls: open polylines of zero thickness, each (P, 2) vertices.
        segments: (S, 4) ``x0 y0 x1 y1``: every polygon edge and wall piece (not boxes, not
            the arena), the shapes the LiDAR intersects one segment at a time.
    """

    def __init__(
        self,
        bounds: Sequence[float],
        boxes: npt.ArrayLike = (),
        polygons: Sequence[np.ndarray] = (),
        walls: Sequence[np.ndarray] = (),
    ) -> None:
        self.bounds = _readonly(np.asarray(bounds, dtype=np.float64).reshape(4))
        self.boxes = _readonly(np.asarray(boxes, dtype=np.float64).reshape(-1, 4))
        self.polygons = tuple(
            _readonly(np.asarray(p, dtype=np.float64).reshape(-1, 2)) for p in polygons
        )
        self.walls = tuple(_readonly(np.asarray(w, dtype=np.float64).reshape(-1, 2)) for w in walls)
        pieces = [np.hstack([p, np.roll(p, -1, axis=0)]) for p in self.polygons]
        pieces += [np.hstack([w[:-1], w[1:]]) for w in self.walls]
        self.segments = _readonly(np.vstack(pieces) if pieces else np.zeros((0, 4)))
        # which polygon each polygon edge belongs to (edges of walls come after all polygon edges)
        owner = [np.full(len(p), i) for i, p in enumerate(self.polygons)]
        self._edge_polygon = np.concatenate(owner) if owner else np.zeros(0, dtype=int)

    def all_segments(self) -> np.ndarray:
        """Every static boundary as segments (S', 4): arena walls, box edges, polygons, walls."""
        xmin, ymin, xmax, ymax = self.bounds
        out = [
            _box_edges(np.array([[xmin, ymin, xmax, ymax]])),
            _box_edges(self.boxes),
            self.segments,
        ]
        return np.vstack(out)

    def clearance(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Distance from points to the nearest static surface (0 inside an obstacle or outside
        the arena); ``x`` and ``y`` broadcast together."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
        shape, px, py = x.shape, x.ravel(), y.ravel()
        xmin, ymin, xmax, ymax = self.bounds
        d = np.minimum(np.minimum(px - xmin, xmax - px), np.minimum(py - ymin, ymax - py))
        np.maximum(d, 0.0, out=d)
        if len(self.boxes):
            b = self.boxes
            gx = np.maximum(np.maximum(b[:, 0, None] - px, px - b[:, 2, None]), 0.0)
            gy = np.maximum(np.maximum(b[:, 1, None] - py, py - b[:, 3, None]), 0.0)
            np.minimum(d, np.hypot(gx, gy).min(axis=0), out=d)
        if len(self.segments):
            np.minimum(d, point_segment_distance(px, py, self.segments).min(axis=0), out=d)
        if self.polygons:
            d[self.inside_polygon(px, py) >= 0] = 0.0
        return d.reshape(shape)

    def inside_polygon(self, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        """Index of the polygon containing each point (even-odd rule), or -1: shape (P,)."""
        n_edges = len(self._edge_polygon)
        x0, y0, x1, y1 = (self.segments[:n_edges, i, None] for i in range(4))
        straddle = (y0 > py) != (y1 > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = x0 + (py - y0) * (x1 - x0) / (y1 - y0)
        crossing = straddle & (px < x_cross)
        member = np.zeros((len(self.polygons), n_edges))
        member[self._edge_polygon, np.arange(n_edges)] = 1.0
        odd = (member @ crossing.astype(np.float64)).astype(int) % 2 == 1
        return np.where(odd.any(axis=0), odd.argmax(axis=0), -1)


def _box_edges(boxes: np.ndarray) -> np.ndarray:
    x0, y0, x1, y1 = (boxes[:, i] for i in range(4))
    edges = [(x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)]
    return np.stack([np.stack(e, axis=1) for e in edges], axis=1).reshape(-1, 4)
