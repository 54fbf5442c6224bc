"""Scenario files: the layout of a world (arena, start, goal, static and moving obstacles).

A scenario is a YAML file in metres (x right, y up; by default the arena's lower-left corner is
the origin)::

    name: train
    description: 3 static boxes and 7 moving discs
    arena: {width: 5.0, height: 3.0}
    start: [0.5, 0.5]
    start_heading: 0.46          # rad, optional: by default the robot faces the goal
    goal: [4.5, 2.5]
    static:                      # the four arena walls are always there
      - {type: rect, min: [1.5, 1.8], max: [1.8, 2.4]}
      - {type: polygon, points: [[3.0, 0.2], [3.4, 0.2], [3.2, 0.6]]}
      - {type: wall, points: [[0.0, 2.0], [0.8, 2.0]]}      # a thin polyline
      - {type: circle, center: [4.0, 1.0], radius: 0.15}
    moving:
      - {type: patrol, radius: 0.12, speed: [0.03, 0.08], waypoints: [[1.2, 0.3], [1.2, 1.6]]}
      - {type: bounce, radius: 0.13, speed: 0.05, region: {min: [2.5, 1.0], max: [3.2, 2.2]}}

``speed`` is a range ``[low, high]`` or one number; ``patrol`` obstacles take an optional
``phase: [low, high]`` (fraction of the loop, default [0, 1]), ``bounce`` obstacles an optional
``heading: [low, high]`` (rad, default [-pi, pi]); ``region`` bounds the whole disc.

A world from a map keeps the map's frame (a pose in RViz, in a rosbag and in the scenario is the
same pose): the arena gets an ``origin`` (its lower-left corner) and the map is a ``grid`` shape,
an image beside the YAML whose black pixels are occupied cells (row 0 at the top, as the ROS
map_server draws it)::

    arena: {width: 5.6, height: 5.2, origin: [-2.8, -2.6]}
    static:
      - {type: grid, image: my_lab.grid.png, resolution: 0.05, origin: [-2.8, -2.6]}

More than one route: ``pairs: [{start: [x, y, heading], goal: [x, y]}, ...]`` in place of
``start``/``goal`` (the heading is optional); world ``i`` of a batch drives pair ``i mod P``.

Loading validates everything and refuses, with an :class:`~navdoe.errors.InputError` naming
the file and the key, a bad shape, a missing key, a start or goal outside the arena or inside
an obstacle, and a goal that a disc of the robot's radius cannot reach from its start.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import BeforeValidator, Field, PositiveFloat, ValidationError

from navdoe.config import StrictModel
from navdoe.errors import InputError
from sim.config import RobotConfig
from sim.geometry import StaticGeometry
from sim.obstacles import BOUNCE, PATROL, MovingObstacles
from sim.occupancy_grid import OccupancyGrid

SCENARIO_DIR = Path(__file__).parent / "scenarios"
GRID = 0.01  # m, cell size of the reachability flood fill (coarser in arenas of over MAX_CELLS)
MAX_CELLS = 4_000_000  # cells of the reachability grid at most
PATH_STEP = 0.01  # m, spacing of the samples that check moving obstacles' paths

Point = tuple[float, float]


def _as_range(value: Any) -> Any:
    return (value, value) if isinstance(value, int | float) else value


Range = Annotated[tuple[float, float], BeforeValidator(_as_range)]


class Arena(StrictModel):
    width: PositiveFloat
    height: PositiveFloat
    origin: Point = (0.0, 0.0)


class Box(StrictModel):
    min: Point
    max: Point


class RectSpec(StrictModel):
    type: Literal["rect"]
    min: Point
    max: Point


class PolygonSpec(StrictModel):
    type: Literal["polygon"]
    points: list[Point] = Field(min_length=3)


class WallSpec(StrictModel):
    type: Literal["wall"]
    points: list[Point] = Field(min_length=2)


class CircleSpec(StrictModel):
    type: Literal["circle"]
    center: Point
    radius: PositiveFloat


class GridSpec(StrictModel):
    type: Literal["grid"]
    image: str  # relative to the scenario file's folder
    resolution: PositiveFloat
    origin: Point | None = None  # the lower-left corner of the image; default the arena's


class PairSpec(StrictModel):
    start: list[float] = Field(min_length=2, max_length=3)  # x, y[, heading]
    goal: Point


class BounceSpec(StrictModel):
    type: Literal["bounce"]
    radius: PositiveFloat
    speed: Range
    region: Box
    heading: Range = (-math.pi, math.pi)


class PatrolSpec(StrictModel):
    type: Literal["patrol"]
    radius: PositiveFloat
    speed: Range
    waypoints: list[Point] = Field(min_length=2)
    phase: Range = (0.0, 1.0)


StaticSpec = Annotated[
    RectSpec | PolygonSpec | WallSpec | CircleSpec | GridSpec, Field(discriminator="type")
]
MovingSpec = Annotated[BounceSpec | PatrolSpec, Field(discriminator="type")]


class ScenarioSpec(StrictModel):
    """The YAML file, parsed (shapes and types; the geometry is checked by ``parse_scenario``)."""

    name: str | None = None
    description: str = ""
    arena: Arena
    start: Point | None = None
    start_heading: float | None = None
    goal: Point | None = None
    pairs: list[PairSpec] = Field(default_factory=list)
    static: list[StaticSpec] = Field(default_factory=list)
    moving: list[MovingSpec] = Field(default_factory=list)


@dataclass(frozen=True)
class Reach:
    """Free space connected to each goal: a flood fill on square cells of ``cell`` metres from
    ``origin`` (row = y); cell (i, j) has its centre at ``origin + ((j + 0.5), (i + 0.5)) cell``.

    ``labels`` (H, W) int32 numbers the connected regions of cells whose centre is clear by the
    robot's radius (0: not clear); ``goal_labels`` (P,) is the region of each pair's goal.
    """

    origin: tuple[float, float]
    cell: float
    labels: np.ndarray
    goal_labels: np.ndarray

    def cell_of(self, x: Any, y: Any) -> tuple[Any, Any]:
        """Row and column of the cell holding the point(s) ``(x, y)`` (clamped to the grid)."""
        h, w = self.labels.shape
        i = np.clip(((np.asarray(y) - self.origin[1]) / self.cell).astype(np.intp), 0, h - 1)
        j = np.clip(((np.asarray(x) - self.origin[0]) / self.cell).astype(np.intp), 0, w - 1)
        return i, j

    def mask(self, pair: int = 0) -> np.ndarray:
        """(H, W) bool: the cells from which a robot disc can reach pair ``pair``'s goal."""
        return self.labels == self.goal_labels[pair]


@dataclass(frozen=True)
class Scenario:
    """A validated scenario, compiled to arrays.

    Attributes:
        name, description, source: the scenario's name, its one-line description, its file.
        origin: (2,) the arena's lower-left corner; width, height: its size (m): it spans
            ``origin + [0, width] x [0, height]`` (``bounds``).
        starts: (P, 3) start poses ``x, y, heading`` and goals: (P, 2) goal positions of its P
            start-goal pairs (one unless the file lists ``pairs``); start, goal: pair 0's.
        geometry: the static geometry (arena walls, boxes, polygons, walls, circles, grid).
        moving: the moving obstacles.
        robot_radius: the disc radius the scenario was validated for.
        reach: the free space connected to each goal (:class:`Reach`).
        data: the file's content as parsed YAML (to validate it again for another robot).
    """

    name: str
    description: str
    source: str
    origin: np.ndarray
    width: float
    height: float
    starts: np.ndarray
    goals: np.ndarray
    geometry: StaticGeometry
    moving: MovingObstacles
    robot_radius: float
    reach: Reach
    data: dict[str, Any] = field(repr=False)

    @property
    def start(self) -> np.ndarray:
        """(3,) the first pair's start pose."""
        return self.starts[0]

    @property
    def goal(self) -> np.ndarray:
        """(2,) the first pair's goal."""
        return self.goals[0]

    @property
    def pair_count(self) -> int:
        """The number P of start-goal pairs."""
        return len(self.goals)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``x0 y0 x1 y1`` of the arena (m)."""
        x0, y0 = (float(v) for v in self.origin)
        return x0, y0, x0 + self.width, y0 + self.height

    def is_reachable(self, x: np.ndarray, y: np.ndarray, pair: Any = 0) -> np.ndarray:
        """Whether a robot centred at each point is connected through free space to the goal of
        ``pair`` (an index, or one per point)."""
        reach = self.reach
        return reach.labels[reach.cell_of(x, y)] == reach.goal_labels[pair]

    def for_robot(self, radius: float) -> Scenario:
        """This scenario validated for a robot of another radius (itself for the same radius)."""
        if radius == self.robot_radius:
            return self
        return _compile(self.data, self.source, radius)


def list_scenarios() -> list[str]:
    """Names of the packaged scenarios (``sim/scenarios/*.yaml``): train, test, then the rest."""
    first = ("train", "test")
    return sorted(
        (p.stem for p in SCENARIO_DIR.glob("*.yaml")),
        key=lambda n: (n not in first, first.index(n) if n in first else 0, n),
    )


def scenario_path(name_or_path: str | Path) -> Path:
    """The file of a packaged scenario name, or the given path to a YAML file."""
    text = str(name_or_path)
    if text.endswith((".yaml", ".yml")) or Path(text).is_file():
        path = Path(text)
        if not path.is_file():
            raise InputError(path, None, "an existing scenario YAML file (not found)")
        return path
    path = SCENARIO_DIR / f"{text}.yaml"
    if not path.is_file():
        raise InputError(
            "scenario", text, f"one of {', '.join(list_scenarios())} or a path to a YAML file"
        )
    return path


def load_scenario(name_or_path: str | Path, robot_radius: float = RobotConfig().radius) -> Scenario:
    """Load and validate a packaged scenario (``train``, ``test``, ``E1-1``, ...) or a YAML file."""
    path = scenario_path(name_or_path).resolve()
    return _load_cached(str(path), path.stat().st_mtime_ns, float(robot_radius))


@functools.lru_cache(maxsize=64)
def _load_cached(path: str, mtime_ns: int, robot_radius: float) -> Scenario:
    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except yaml.YAMLError as err:
        raise InputError(path, None, f"valid YAML ({' '.join(str(err).split())})") from None
    return parse_scenario(data, path, robot_radius)


def parse_scenario(
    data: Any, source: str = "<scenario>", robot_radius: float = RobotConfig().radius
) -> Scenario:
    """Validate a scenario given as a dict (the content of a YAML file) and compile it."""
    if not isinstance(data, dict):
        raise InputError(source, None, "a mapping with the keys arena, start, goal, static, moving")
    return _compile(data, source, robot_radius)


def _key(loc: tuple[Any, ...], err_type: str) -> str:
    parts: list[str] = []
    for i, item in enumerate(loc):
        if isinstance(item, int):
            parts[-1] += f"[{item}]"
        elif i == 2 and loc[0] in ("static", "moving") and isinstance(loc[1], int):
            continue  # the tag pydantic inserts for a discriminated union
        else:
            parts.append(str(item))
    key = ".".join(parts)
    return f"{key}.type" if err_type.startswith("union_tag") else key


def _compile(data: dict[str, Any], source: str, robot_radius: float) -> Scenario:
    try:
        spec = ScenarioSpec.model_validate(data)
    except ValidationError as err:
        e = err.errors()[0]
        if e["type"] == "union_tag_not_found":
            msg = (
                "a shape type (one of rect, polygon, wall, circle, grid for static; bounce, "
                "patrol for moving)"
            )
        elif e["type"] == "missing":
            msg = "a value (missing)"
        else:
            msg = f"{e['msg']} (got {e.get('input')!r})"
        raise InputError(source, _key(tuple(e["loc"]), e["type"]), msg) from None
    w, h = spec.arena.width, spec.arena.height
    origin = np.array(spec.arena.origin, dtype=np.float64)
    geometry, shapes = _static_geometry(spec, source)
    moving = _moving_obstacles(spec, source, geometry)
    routes = _routes(spec, source)
    x0, y0, x1, y1 = geometry.bounds
    for key, p in routes.points():
        if not (x0 < p[0] < x1 and y0 < p[1] < y1):
            raise InputError(
                source,
                key,
                f"a point inside the arena ({x0:g}, {x1:g}) x ({y0:g}, {y1:g}) "
                f"(got {tuple(p.tolist())})",
            )
    for key, goal in routes.goals():
        for i, shape in enumerate(shapes):
            if shape.clearance(goal[0], goal[1]) == 0.0 and spec.static[i].type != "wall":
                raise InputError(
                    source, key, f"a point outside every obstacle (it is inside static[{i}])"
                )
    for key, start in routes.starts():
        clear = float(geometry.clearance(start[0], start[1]))
        if clear < robot_radius:
            raise InputError(
                source,
                key,
                f"a position where the robot's disc (radius {robot_radius:g} m) touches no wall "
                f"or obstacle (it is {clear:.3f} m from the nearest one)",
            )
    reach = _reach(geometry, routes, robot_radius)
    for (key, start), pair in zip(routes.starts(), range(len(routes.goal)), strict=True):
        if not reach.labels[reach.cell_of(start[0], start[1])] == reach.goal_labels[pair]:
            raise InputError(
                source,
                key.replace("start", "goal"),
                f"a goal that a robot disc of radius {robot_radius:g} m can reach from the start "
                f"(no free path; flood fill on a {reach.cell:g} m grid)",
            )
    scenario = Scenario(
        name=spec.name or Path(source).stem,
        description=spec.description,
        source=str(source),
        origin=origin,
        width=w,
        height=h,
        starts=routes.start_poses(),
        goals=np.array(routes.goal, dtype=np.float64),
        geometry=geometry,
        moving=moving,
        robot_radius=robot_radius,
        reach=reach,
        data=data,
    )
    for a in (scenario.origin, scenario.starts, scenario.goals, reach.labels, reach.goal_labels):
        a.flags.writeable = False
    return scenario


@dataclass
class _Routes:
    """The start-goal pairs of a spec and the keys that name them in messages."""

    start: list[np.ndarray]  # (2,) each
    heading: list[float | None]
    goal: list[np.ndarray]
    keys: list[str]  # "" for the top-level start/goal, "pairs[i]." for a pair

    def points(self) -> list[tuple[str, np.ndarray]]:
        return [*self.starts(), *self.goals()]

    def starts(self) -> list[tuple[str, np.ndarray]]:
        return [(f"{k}start", p) for k, p in zip(self.keys, self.start, strict=True)]

    def goals(self) -> list[tuple[str, np.ndarray]]:
        return [(f"{k}goal", p) for k, p in zip(self.keys, self.goal, strict=True)]

    def start_poses(self) -> np.ndarray:
        """(P, 3) start poses, by default facing the goal."""
        poses = [
            [s[0], s[1], math.atan2(g[1] - s[1], g[0] - s[0]) if th is None else th]
            for s, th, g in zip(self.start, self.heading, self.goal, strict=True)
        ]
        return np.array(poses, dtype=np.float64)


def _routes(spec: ScenarioSpec, source: str) -> _Routes:
    """The spec's start and goal, or its ``pairs`` (not both)."""
    if spec.pairs:
        for key in ("start", "goal", "start_heading"):
            if getattr(spec, key) is not None:
                raise InputError(source, key, "either start and goal, or pairs, not both")
        return _Routes(
            [np.array(p.start[:2], dtype=np.float64) for p in spec.pairs],
            [p.start[2] if len(p.start) == 3 else None for p in spec.pairs],
            [np.array(p.goal, dtype=np.float64) for p in spec.pairs],
            [f"pairs[{i}]." for i in range(len(spec.pairs))],
        )
    for key in ("start", "goal"):
        if getattr(spec, key) is None:
            raise InputError(source, key, "a value (missing; or a list of pairs)")
    assert spec.start is not None and spec.goal is not None
    return _Routes(
        [np.array(spec.start, dtype=np.float64)],
        [spec.start_heading],
        [np.array(spec.goal, dtype=np.float64)],
        [""],
    )


def _static_geometry(
    spec: ScenarioSpec, source: str
) -> tuple[StaticGeometry, list[StaticGeometry]]:
    """The scenario's static geometry, and one geometry per static shape (for messages)."""
    w, h = spec.arena.width, spec.arena.height
    ax, ay = spec.arena.origin
    unbounded = (-np.inf, -np.inf, np.inf, np.inf)
    boxes, polygons, walls, circles, shapes = [], [], [], [], []
    grid: OccupancyGrid | None = None
    inside = f"inside the arena [{ax:g}, {ax + w:g}] x [{ay:g}, {ay + h:g}]"
    for i, item in enumerate(spec.static):
        key = f"static[{i}]"
        if item.type == "grid":
            if grid is not None:
                raise InputError(source, key, "one grid per scenario (a second one is here)")
            grid = _grid(item, (ax, ay), source, key)
            shapes.append(StaticGeometry(unbounded, grid=grid))
            continue
        if item.type == "circle":
            (cx, cy), r = item.center, item.radius
            pts = np.array([[cx - r, cy - r], [cx + r, cy + r]])
        else:
            pts = np.array(
                [item.min, item.max] if item.type == "rect" else item.points, dtype=np.float64
            )
        if (
            pts[:, 0].min() < ax
            or pts[:, 1].min() < ay
            or pts[:, 0].max() > ax + w
            or pts[:, 1].max() > ay + h
        ):
            raise InputError(source, key, f"a shape {inside}")
        if item.type == "circle":
            circles.append([cx, cy, r])
            shapes.append(StaticGeometry(unbounded, circles=[circles[-1]]))
        elif item.type == "rect":
            if not (pts[1] > pts[0]).all():
                raise InputError(
                    source,
                    f"{key}.max",
                    f"a corner above and right of min {tuple(item.min)} (got {tuple(item.max)})",
                )
            boxes.append(pts.ravel())
            shapes.append(StaticGeometry(unbounded, boxes=[pts.ravel()]))
        elif item.type == "polygon":
            x, y = pts[:, 0], pts[:, 1]
            if abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) < 1e-12:
                raise InputError(
                    source, f"{key}.points", "the vertices of a polygon with a non-zero area"
                )
            polygons.append(pts)
            shapes.append(StaticGeometry(unbounded, polygons=[pts]))
        else:
            if (np.hypot(*np.diff(pts, axis=0).T) == 0).any():
                raise InputError(
                    source, f"{key}.points", "a polyline without repeated consecutive points"
                )
            walls.append(pts)
            shapes.append(StaticGeometry(unbounded, walls=[pts]))
    bounds = (ax, ay, ax + w, ay + h)
    return StaticGeometry(bounds, boxes, polygons, walls, circles, grid), shapes


def _grid(item: GridSpec, arena_origin: Point, source: str, key: str) -> OccupancyGrid:
    """The occupancy grid of a ``grid`` shape: its image's dark pixels (< 128) are occupied."""
    path = Path(source).parent / item.image
    origin = item.origin if item.origin is not None else arena_origin
    return OccupancyGrid(_grid_image(str(path.resolve()), source, f"{key}.image"),
                         item.resolution, origin)  # fmt: skip


def _grid_image(path: str, source: str, key: str) -> np.ndarray:
    """(H, W) bool occupied cells of a grid image, row 0 at the bottom."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            pixels = np.asarray(im.convert("L"))
    except FileNotFoundError:
        raise InputError(
            source, key, f"an image file beside the scenario ({path} not found)"
        ) from None
    except (UnidentifiedImageError, OSError) as err:
        raise InputError(source, key, f"a PNG or PGM image ({path}: {err})") from None
    return pixels[::-1] < 128


def _moving_obstacles(spec: ScenarioSpec, source: str, geometry: StaticGeometry) -> MovingObstacles:
    x0, y0, x1, y1 = geometry.bounds
    inner = StaticGeometry(
        (-np.inf, -np.inf, np.inf, np.inf),
        geometry.boxes,
        geometry.polygons,
        geometry.walls,
        geometry.circles,
        geometry.grid,
    )
    m = len(spec.moving)
    n_vertices = max([len(o.waypoints) for o in spec.moving if o.type == "patrol"], default=1)
    kinds = np.zeros(m, dtype=int)
    radii = np.zeros(m)
    speed = np.zeros((m, 2))
    region = np.full((m, 4), np.nan)
    heading = np.zeros((m, 2))
    waypoints = np.zeros((m, n_vertices, 2))
    phase = np.zeros((m, 2))
    for i, o in enumerate(spec.moving):
        key = f"moving[{i}]"
        r = o.radius
        radii[i] = r
        if not 0 <= o.speed[0] <= o.speed[1]:
            raise InputError(
                source,
                f"{key}.speed",
                f"a range [low, high] with 0 <= low <= high (got {list(o.speed)})",
            )
        speed[i] = o.speed
        if o.type == "bounce":
            kinds[i] = BOUNCE
            lo, hi = np.array(o.region.min) + r, np.array(o.region.max) - r
            if not (hi > lo).all():
                raise InputError(
                    source,
                    f"{key}.region",
                    f"a region wider and taller than the disc (diameter {2 * r:g} m)",
                )
            if lo[0] < x0 + r or lo[1] < y0 + r or hi[0] > x1 - r or hi[1] > y1 - r:
                raise InputError(
                    source,
                    f"{key}.region",
                    f"a region inside the arena [{x0:g}, {x1:g}] x [{y0:g}, {y1:g}]",
                )
            if o.heading[0] > o.heading[1]:
                raise InputError(
                    source,
                    f"{key}.heading",
                    f"a range [low, high] with low <= high (got {list(o.heading)})",
                )
            region[i] = [*lo, *hi]
            heading[i] = o.heading
            gx, gy = np.meshgrid(
                np.arange(lo[0], hi[0] + PATH_STEP, PATH_STEP),
                np.arange(lo[1], hi[1] + PATH_STEP, PATH_STEP),
            )
            samples = np.stack(
                [np.minimum(gx, hi[0]).ravel(), np.minimum(gy, hi[1]).ravel()], axis=1
            )
            where = f"{key}.region"
        else:
            kinds[i] = PATROL
            pts = np.array(o.waypoints, dtype=np.float64)
            if (
                (pts[:, 0] < x0 + r).any()
                or (pts[:, 1] < y0 + r).any()
                or (pts[:, 0] > x1 - r).any()
                or (pts[:, 1] > y1 - r).any()
            ):
                raise InputError(
                    source,
                    f"{key}.waypoints",
                    f"points at least the radius {r:g} m inside the arena",
                )
            loop = np.vstack([pts, pts[:1]])
            seg_len = np.hypot(*np.diff(loop, axis=0).T)
            if seg_len.sum() == 0:
                raise InputError(source, f"{key}.waypoints", "at least two distinct points")
            if o.phase[0] > o.phase[1]:
                raise InputError(
                    source,
                    f"{key}.phase",
                    f"a range [low, high] with low <= high (got {list(o.phase)})",
                )
            waypoints[i] = np.vstack([pts, np.repeat(pts[:1], n_vertices - len(pts), axis=0)])
            phase[i] = o.phase
            samples = np.vstack(
                [
                    a
                    + np.linspace(0.0, 1.0, max(2, int(np.ceil(length / PATH_STEP)) + 1))[:, None]
                    * (b - a)
                    for a, b, length in zip(loop[:-1], loop[1:], seg_len, strict=True)
                ]
            )
            where = f"{key}.waypoints"
        clear = inner.clearance(samples[:, 0], samples[:, 1])
        if clear.min() < r:
            x, y = samples[int(np.argmin(clear))]
            raise InputError(
                source,
                where,
                f"a path that keeps the disc (radius {r:g} m) off the static obstacles "
                f"(it hits one near ({x:.2f}, {y:.2f}))",
            )
    return MovingObstacles(kinds, radii, speed, region, heading, waypoints, phase)


def _reach(geometry: StaticGeometry, routes: _Routes, radius: float) -> Reach:
    """The cells whose centre is clear by ``radius``, labelled by connected region (4-neighbour
    flood fill), and the region of each goal: :class:`Reach`."""
    from scipy import ndimage  # imported here: it is slow to import and only loading needs it

    x0, y0, x1, y1 = geometry.bounds
    w, h = x1 - x0, y1 - y0
    cell = max(GRID, math.sqrt(w * h / MAX_CELLS))
    ny, nx = int(np.ceil(h / cell)), int(np.ceil(w / cell))
    cy, cx = y0 + (np.arange(ny) + 0.5) * cell, x0 + (np.arange(nx) + 0.5) * cell
    free = geometry.clearance(cx[None, :], cy[:, None]) >= radius
    probe = Reach((x0, y0), cell, np.zeros((ny, nx), np.int32), np.zeros(0, np.int32))
    for _, p in routes.points():
        if geometry.clearance(p[0], p[1]) >= radius:
            free[probe.cell_of(p[0], p[1])] = True  # free even if its cell's centre is not
    labels, _ = ndimage.label(free)
    labels = labels.astype(np.int32)
    goal_labels = np.array(
        [labels[probe.cell_of(g[0], g[1])] for _, g in routes.goals()], dtype=np.int32
    )
    goal_labels[goal_labels == 0] = -1  # a goal no disc can stand on is reachable from nowhere
    return Reach((x0, y0), cell, labels, goal_labels)
