"""Worlds from outside: a ROS map_server map or a Gazebo world as the static part of a scenario.

:func:`from_map` and :func:`from_world` give an :class:`ImportedWorld`: the scenario's content
without its routes (``arena`` and ``static``), the static geometry to draw routes in, and for a
map the occupancy image to write beside the scenario. :func:`scenario_data` adds the routes
(a start and a goal, or pairs) and :func:`write_scenario` writes the files; ``doe scenario
import`` does all three. The world keeps the frame of its file: an (x, y) in RViz, in a rosbag
and in the scenario is the same point.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml

from navdoe.atomic import write_with
from navdoe.errors import InputError
from sim.geometry import StaticGeometry
from sim.occupancy_grid import OccupancyGrid

AXIS_ALIGNED = 1e-9  # rad: a box turned by less than this (mod pi/2) is a rect, not a polygon


@dataclass(frozen=True, eq=False)
class ImportedWorld:
    """The static world of a map or a Gazebo file.

    Attributes:
        name, description: for the scenario.
        data: the scenario's ``arena`` and ``static`` (YAML-ready: lists and floats).
        geometry: the same as a :class:`~sim.geometry.StaticGeometry`.
        grid: the occupancy grid (a map; None for a Gazebo world), written as ``<name>.grid.png``.
        unknown: (H, W) bool, the grid's cells the map did not know (None for a Gazebo world).
        warnings: what the reading changed or skipped, one sentence each.
    """

    name: str
    description: str
    data: dict[str, Any]
    geometry: StaticGeometry
    grid: OccupancyGrid | None = None
    unknown: np.ndarray | None = None
    warnings: list[str] = field(default_factory=list)

    def where(self, x: float, y: float) -> str | None:
        """Why a robot cannot stand at (x, y) for a reason the scenario cannot name (an unknown
        cell of the map), else None."""
        if self.grid is None or self.unknown is None:
            return None
        (x0, y0), res = self.grid.origin, self.grid.resolution
        i, j = int(math.floor((y - y0) / res)), int(math.floor((x - x0) / res))
        h, w = self.unknown.shape
        if 0 <= i < h and 0 <= j < w and self.unknown[i, j]:
            return "an unknown cell of the map (unknown cells are obstacles; --unknown free)"
        return None


def from_map(
    path: str | Path,
    unknown: Literal["occupied", "free"] = "occupied",
    min_blob: int = 0,
    name: str | None = None,
) -> ImportedWorld:
    """A map_server map (YAML + image, ``sim.mapfile``) as a world: its occupied cells, and its
    unknown cells unless ``unknown="free"``, are obstacles (specks of fewer than ``min_blob``
    occupied cells dropped); the grid is cropped to the known free space with a wall of cells
    around it."""
    from sim import mapfile

    path = Path(path)
    m = mapfile.read_map(path)
    mask = mapfile.obstacles(m, unknown, min_blob)
    origin, window = mapfile.crop(m, mask)
    res = m.resolution
    grid = OccupancyGrid(window, res, origin)
    unknown_cells = _window(m.state == mapfile.UNKNOWN, m, origin, window.shape)
    x0, y0, x1, y1 = grid.bounds
    name = name or _default_name(path)
    data = {
        "arena": {"width": _round(x1 - x0), "height": _round(y1 - y0),
                  "origin": [_round(x0), _round(y0)]},
        "static": [{"type": "grid", "image": f"{name}.grid.png", "resolution": res,
                    "origin": [_round(x0), _round(y0)]}],
    }  # fmt: skip
    dropped = f", specks under {min_blob} cells dropped" if min_blob > 1 else ""
    description = (f"{path.name} (map_server, {res:g} m cells, unknown cells "
                   f"{'free' if unknown == 'free' else 'as obstacles'}{dropped})")  # fmt: skip
    return ImportedWorld(name, description, data, StaticGeometry((x0, y0, x1, y1), grid=grid),
                         grid, unknown_cells, list(m.warnings))  # fmt: skip


def from_world(
    path: str | Path,
    models: Sequence[str | Path] = (),
    z_range: tuple[float, float] = (0.0, 0.2),
    margin: float = 0.0,
    name: str | None = None,
) -> ImportedWorld:
    """A Gazebo world's static boxes and upright cylinders (``sim.sdf``) as a world: boxes
    turned by a multiple of 90 degrees become ``rect``s, others ``polygon``s, cylinders
    ``circle``s; the arena is their bounding box, ``margin`` metres wider on every side."""
    from sim import sdf

    path = Path(path)
    shapes = sdf.read_world(path, models, z_range)
    static: list[dict[str, Any]] = []
    boxes, polygons = [], []
    for row, corners in zip(shapes.boxes, sdf.box_corners(shapes.boxes), strict=True):
        if _axis_aligned(row[4]):
            lo, hi = corners.min(axis=0), corners.max(axis=0)
            boxes.append([*lo, *hi])
            static.append({"type": "rect", "min": _point(lo), "max": _point(hi)})
        else:
            polygons.append(corners)
            static.append({"type": "polygon", "points": [_point(c) for c in corners]})
    for x, y, r in shapes.cylinders:
        static.append({"type": "circle", "center": _point((x, y)), "radius": _round(r)})
    points = [c for c in sdf.box_corners(shapes.boxes).reshape(-1, 2)]
    points += [p for x, y, r in shapes.cylinders for p in ((x - r, y - r), (x + r, y + r))]
    lo = np.min(points, axis=0) - margin
    hi = np.max(points, axis=0) + margin
    # to the millimetre, a millimetre wider each side: the shapes' rounded coordinates stay inside
    x0, y0, x1, y1 = (math.floor(lo[0] * 1000) / 1000 - 0.001,
                      math.floor(lo[1] * 1000) / 1000 - 0.001,
                      math.ceil(hi[0] * 1000) / 1000 + 0.001,
                      math.ceil(hi[1] * 1000) / 1000 + 0.001)  # fmt: skip
    width, height = _round(x1 - x0), _round(y1 - y0)
    x0, y0 = _round(x0), _round(y0)
    data = {"arena": {"width": width, "height": height, "origin": [x0, y0]}, "static": static}
    geometry = StaticGeometry((x0, y0, x0 + width, y0 + height), boxes, polygons, (),
                              shapes.cylinders)  # fmt: skip
    description = (f"{path.name} (Gazebo: {len(shapes.boxes)} boxes, {len(shapes.cylinders)} "
                   f"cylinders)")  # fmt: skip
    return ImportedWorld(name or path.stem, description, data, geometry,
                         warnings=list(shapes.warnings))  # fmt: skip


def scenario_data(
    world: ImportedWorld,
    name: str,
    start: Sequence[float] | None = None,
    goal: Sequence[float] | None = None,
    pairs: Sequence[dict[str, Any]] = (),
    grid_file: str | None = None,
) -> dict[str, Any]:
    """The scenario's content: the world with a ``start`` and a ``goal``, or ``pairs``; a map's
    cells in the image ``grid_file`` beside the scenario (default ``<name>.grid.png``)."""
    data: dict[str, Any] = {"name": name, "description": world.description, **world.data}
    if data["static"] and data["static"][0]["type"] == "grid":
        data["static"] = [{**data["static"][0], "image": grid_file or f"{name}.grid.png"},
                          *data["static"][1:]]  # fmt: skip
    if pairs:
        data["pairs"] = [{"start": _point(p["start"]), "goal": _point(p["goal"])} for p in pairs]
    else:
        assert start is not None and goal is not None
        data["start"], data["goal"] = _point(start[:2]), _point(goal)
        if len(start) > 2:
            data["start_heading"] = _round(start[2])
    return data


def write_scenario(out: Path, data: dict[str, Any], world: ImportedWorld) -> list[Path]:
    """Write the scenario YAML ``out`` and, for a map, its occupancy image beside it
    (black: occupied), each atomically; the files written."""
    written = []
    if world.grid is not None:
        from PIL import Image

        image = out.parent / data["static"][0]["image"]
        pixels = np.where(world.grid.occupied[::-1], 0, 255).astype(np.uint8)
        write_with(image, lambda tmp: Image.fromarray(pixels).save(tmp, format="PNG"))
        written.append(image)
    header = (f"# {data['name']}: imported from {data['description']}; coordinates in the "
              "file's frame (the map frame of RViz)\n")  # fmt: skip
    text = header + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)
    write_with(out, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))
    return [out, *written]


def _window(mask: np.ndarray, m: Any, origin: tuple[float, float], shape: tuple[int, ...]
            ) -> np.ndarray:  # fmt: skip
    """``mask`` (the map's cells) over the cropped window at ``origin`` (False beyond the map)."""
    res = m.resolution
    r0 = int(round((origin[1] - m.origin[1]) / res))
    c0 = int(round((origin[0] - m.origin[0]) / res))
    out = np.zeros(shape, dtype=bool)
    h, w = mask.shape
    rs, cs = slice(max(r0, 0), min(r0 + shape[0], h)), slice(max(c0, 0), min(c0 + shape[1], w))
    out[rs.start - r0 : rs.stop - r0, cs.start - c0 : cs.stop - c0] = mask[rs, cs]
    return out


def _default_name(path: Path) -> str:
    """A map's name: its file's stem, or its folder's name for the usual ``map.yaml``."""
    return path.parent.name if path.stem == "map" and path.parent.name else path.stem


def _axis_aligned(yaw: float) -> bool:
    turn = math.remainder(yaw, math.pi / 2)
    return abs(turn) < AXIS_ALIGNED


def _round(v: float) -> float:
    return round(float(v), 6)


def _point(p: Sequence[float] | np.ndarray) -> list[float]:
    return [_round(v) for v in p]


def check_route_point(
    world: ImportedWorld, source: str, key: str | None, p: Sequence[float]
) -> None:
    """Refuse a start or goal that lies in an unknown cell of the map (the scenario's own
    checks name the others)."""
    why = world.where(float(p[0]), float(p[1]))
    if why:
        raise InputError(source, key, f"a point in the map's known free space (it is in {why})")
