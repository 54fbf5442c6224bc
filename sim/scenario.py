"""Scenario files: the layout of a world (arena, start, goal, static and moving obstacles).

A scenario is a YAML file in metres (x right, y up, origin at the arena's lower-left corner)::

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
    moving:
      - {type: patrol, radius: 0.12, speed: [0.03, 0.08], waypoints: [[1.2, 0.3], [1.2, 1.6]]}
      - {type: bounce, radius: 0.13, speed: 0.05, region: {min: [2.5, 1.0], max: [3.2, 2.2]}}

``speed`` is a range ``[low, high]`` or one number; ``patrol`` obstacles take an optional
``phase: [low, high]`` (fraction of the loop, default [0, 1]), ``bounce`` obstacles an optional
``heading: [low, high]`` (rad, default [-pi, pi]); ``region`` bounds the whole disc.
Loading validates everything and refuses, with an :class:`~navdoe.errors.InputError` naming
the file and the key, a bad shape, a missing key, a start or goal outside the arena or inside
an obstacle, and a goal that a disc of the robot's radius cannot reach from the start.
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

SCENARIO_DIR = Path(__file__).parent / "scenarios"
GRID = 0.01  # m, cell size of the reachability flood fill
PATH_STEP = 0.01  # m, spacing of the samples that check moving obstacles' paths

Point = tuple[float, float]


def _as_range(value: Any) -> Any:
    return (value, value) if isinstance(value, int | float) else value


Range = Annotated[tuple[float, float], BeforeValidator(_as_range)]


class Arena(StrictModel):
    width: PositiveFloat
    height: PositiveFloat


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


StaticSpec = Annotated[RectSpec | PolygonSpec | WallSpec, Field(discriminator="type")]
MovingSpec = Annotated[BounceSpec | PatrolSpec, Field(discriminator="type")]


class ScenarioSpec(StrictModel):
    """The YAML file, parsed (shapes and types; the geometry is checked by ``parse_scenario``)."""

    name: str | None = None
    description: str = ""
    arena: Arena
    start: Point
    start_heading: float | None = None
    goal: Point
    static: list[StaticSpec] = Field(default_factory=list)
    moving: list[MovingSpec] = Field(default_factory=list)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario, compiled to arrays.

    Attributes:
        name, description, source: the scenario's name, its one-line description, its file.
        width, height: the arena (m); it spans [0, width] x [0, height].
        start: (3,) start pose ``x, y, heading``; goal: (2,) goal position.
        geometry: the static geometry (arena walls, boxes, polygons, walls).
        moving: the moving obstacles.
        robot_radius: the disc radius the scenario was validated for.
        reachable: (H, W) bool grid of ``GRID``-sized cells (row = y) from which a robot disc
            can reach the goal; cell (i, j) has its centre at ((j + 0.5) GRID, (i + 0.5) GRID).
        data: the file's content as parsed YAML (to validate it again for another robot).
    """

    name: str
    description: str
    source: str
    width: float
    height: float
    start: np.ndarray
    goal: np.ndarray
    geometry: StaticGeometry
    moving: MovingObstacles
    robot_radius: float
    reachable: np.ndarray
    data: dict[str, Any] = field(repr=False)

    def is_reachable(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Whether a robot centred at each point is connected to the goal through free space."""
        return self.reachable[_cell(x, y, self.reachable.shape)]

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
            msg = "a shape type (one of rect, polygon, wall for static; bounce, patrol for moving)"
        elif e["type"] == "missing":
            msg = "a value (missing)"
        else:
            msg = f"{e['msg']} (got {e.get('input')!r})"
        raise InputError(source, _key(tuple(e["loc"]), e["type"]), msg) from None
    w, h = spec.arena.width, spec.arena.height
    geometry, shapes = _static_geometry(spec, source)
    moving = _moving_obstacles(spec, source, geometry)
    start = np.array(spec.start, dtype=np.float64)
    goal = np.array(spec.goal, dtype=np.float64)
    for key, p in (("start", start), ("goal", goal)):
        if not (0 < p[0] < w and 0 < p[1] < h):
            raise InputError(
                source,
                key,
                f"a point inside the arena (0, {w:g}) x (0, {h:g}) (got {tuple(p.tolist())})",
            )
    for i, shape in enumerate(shapes):
        if shape.clearance(goal[0], goal[1]) == 0.0 and spec.static[i].type != "wall":
            raise InputError(
                source, "goal", f"a point outside every obstacle (it is inside static[{i}])"
            )
    clear = float(geometry.clearance(start[0], start[1]))
    if clear < robot_radius:
        raise InputError(
            source,
            "start",
            f"a position where the robot's disc (radius {robot_radius:g} m) touches no wall or "
            f"obstacle (it is {clear:.3f} m from the nearest one)",
        )
    reachable = _reachable_grid(geometry, w, h, start, goal, robot_radius)
    if not reachable[_cell(start[0], start[1], reachable.shape)]:
        raise InputError(
            source,
            "goal",
            f"a goal that a robot disc of radius {robot_radius:g} m can reach from the start "
            f"(no free path; flood fill on a {GRID:g} m grid)",
        )
    heading = spec.start_heading
    if heading is None:
        heading = math.atan2(goal[1] - start[1], goal[0] - start[0])
    scenario = Scenario(
        name=spec.name or Path(source).stem,
        description=spec.description,
        source=str(source),
        width=w,
        height=h,
        start=np.array([start[0], start[1], heading]),
        goal=goal,
        geometry=geometry,
        moving=moving,
        robot_radius=robot_radius,
        reachable=reachable,
        data=data,
    )
    for a in (scenario.start, scenario.goal, reachable):
        a.flags.writeable = False
    return scenario


def _static_geometry(
    spec: ScenarioSpec, source: str
) -> tuple[StaticGeometry, list[StaticGeometry]]:
    """The scenario's static geometry, and one geometry per static shape (for messages)."""
    w, h = spec.arena.width, spec.arena.height
    unbounded = (-np.inf, -np.inf, np.inf, np.inf)
    boxes, polygons, walls, shapes = [], [], [], []
    for i, item in enumerate(spec.static):
        key = f"static[{i}]"
        pts = np.array(
            [item.min, item.max] if item.type == "rect" else item.points, dtype=np.float64
        )
        if pts[:, 0].min() < 0 or pts[:, 1].min() < 0 or pts[:, 0].max() > w or pts[:, 1].max() > h:
            raise InputError(source, key, f"a shape inside the arena [0, {w:g}] x [0, {h:g}]")
        if item.type == "rect":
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
    return StaticGeometry((0.0, 0.0, w, h), boxes, polygons, walls), shapes


def _moving_obstacles(spec: ScenarioSpec, source: str, geometry: StaticGeometry) -> MovingObstacles:
    w, h = spec.arena.width, spec.arena.height
    inner = StaticGeometry(
        (-np.inf, -np.inf, np.inf, np.inf), geometry.boxes, geometry.polygons, geometry.walls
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
            if lo[0] < r or lo[1] < r or hi[0] > w - r or hi[1] > h - r:
                raise InputError(
                    source, f"{key}.region", f"a region inside the arena [0, {w:g}] x [0, {h:g}]"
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
                (pts[:, 0] < r).any()
                or (pts[:, 1] < r).any()
                or (pts[:, 0] > w - r).any()
                or (pts[:, 1] > h - r).any()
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


def _reachable_grid(
    geometry: StaticGeometry, w: float, h: float, start: np.ndarray, goal: np.ndarray, radius: float
) -> np.ndarray:
    """Cells whose centre is clear by ``radius`` and connected to the goal's cell (a 4-neighbour
    flood fill)."""
    from scipy import ndimage  # imported here: it is slow to import and only loading needs it

    ny, nx = int(np.ceil(h / GRID)), int(np.ceil(w / GRID))
    cy, cx = (np.arange(ny) + 0.5) * GRID, (np.arange(nx) + 0.5) * GRID
    free = geometry.clearance(cx[None, :], cy[:, None]) >= radius
    for p in (start, goal):
        if geometry.clearance(p[0], p[1]) >= radius:
            free[_cell(p[0], p[1], free.shape)] = True  # free even if its cell's centre is not
    labels, _ = ndimage.label(free)
    goal_label = labels[_cell(goal[0], goal[1], free.shape)]
    return labels == goal_label if goal_label else np.zeros_like(free)


def _cell(x: Any, y: Any, shape: tuple[int, ...]) -> tuple[Any, Any]:
    """Row and column of the grid cell (``GRID`` m) holding the point(s) ``(x, y)``."""
    i = np.clip((np.asarray(y) / GRID).astype(np.intp), 0, shape[0] - 1)
    j = np.clip((np.asarray(x) / GRID).astype(np.intp), 0, shape[1] - 1)
    return i, j
