"""Gazebo worlds (.world / .sdf, SDF 1.4-1.9) read as the 2-D static shapes a LiDAR plane meets.

Only what the simulator can represent is kept: the collision boxes and upright cylinders of
static models, whose vertical extent overlaps ``z_range``. The poses of model, nested models,
link and collision are composed as 3-D rigid transforms (SDF ``<pose>`` is ``x y z roll pitch
yaw``, fixed axes X then Y then Z; ``degrees="true"`` and SDF 1.9's ``rotation_format="quat_xyzw"``
are read too; a ``relative_to`` other than the parent frame is not, and skips the element).
``<include>`` of ``model://NAME`` is resolved from the ``models`` folders (``DIR/NAME``, its
``model.config``'s ``<sdf>`` file or ``model.sdf``), a file path relative to the world's folder
too. Everything skipped, except the ground plane (and an unresolved ``model://ground_plane`` or
``model://sun``, Gazebo's stock floor and light), is said in ``WorldShapes.warnings``. A world's
``<state>`` (the poses Gazebo saved beside the models' own) is not read.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from navdoe.errors import InputError

TILT_TOLERANCE = 1e-3  # rad: a cylinder's axis, or a box's vertical axis, this close to z
STOCK_INCLUDES = ("model://ground_plane", "model://sun")  # no obstacle: silent when unresolved
UNSUPPORTED = "the simulator represents boxes and upright cylinders only"


@dataclass(frozen=True, eq=False)
class WorldShapes:
    """The static shapes of a world, in its frame (m, rad).

    Attributes:
        boxes: (K, 5) ``x y size_x size_y yaw``: a rectangle centred at (x, y), its size_x side
            along the direction yaw, which lies in (-pi/2, pi/2].
        cylinders: (C, 3) ``x y radius``.
        warnings: what was skipped and why, one sentence each.
        source: the world file.
    """

    boxes: np.ndarray
    cylinders: np.ndarray
    warnings: list[str]
    source: Path


def read_world(
    path: str | Path,
    models: Sequence[str | Path] = (),
    z_range: tuple[float, float] = (0.0, 0.2),
) -> WorldShapes:
    """Read the static boxes and cylinders of a Gazebo world (or of one model's SDF file).

    ``models`` are the folders ``<include>``'s ``model://NAME`` is looked up in (as
    GAZEBO_MODEL_PATH); ``z_range`` the heights (m) the robot meets, by default a TurtleBot3
    Burger's body and LiDAR plane. Raises InputError for a file that is not SDF XML and for a
    world with nothing representable left.
    """
    path = Path(path)
    if not z_range[0] < z_range[1]:
        raise ValueError(f"z_range must be (low, high) with low < high, not {z_range}")
    root = _parse(path)
    world = root.find("world")
    if root.tag != "sdf" or (world is None and root.find("model") is None):
        raise InputError(path, None, "an SDF file: <sdf> holding a <world> (or a <model>)")
    walk = _Walk(tuple(Path(d) for d in models), z_range)
    walk.children(root if world is None else world, WORLD, path)
    if not walk.boxes and not walk.cylinders:
        found = "; ".join(walk.warnings[:3]) or "no static model"
        raise InputError(
            path,
            None,
            f"a world with static boxes or cylinders between z {z_range[0]:g} and "
            f"{z_range[1]:g} m (found none: {found})",
        )
    return WorldShapes(
        boxes=_readonly(np.array(walk.boxes, dtype=np.float64).reshape(-1, 5)),
        cylinders=_readonly(np.array(walk.cylinders, dtype=np.float64).reshape(-1, 3)),
        warnings=walk.warnings,
        source=path,
    )


def box_corners(boxes: np.ndarray) -> np.ndarray:
    """(K, 4, 2) corners of ``WorldShapes.boxes`` rows, counterclockwise."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 5)
    half = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64) / 2
    local = half[None] * boxes[:, None, 2:4]  # (K, 4, 2)
    c, s = np.cos(boxes[:, 4])[:, None], np.sin(boxes[:, 4])[:, None]
    x = boxes[:, None, 0] + c * local[..., 0] - s * local[..., 1]
    y = boxes[:, None, 1] + s * local[..., 0] + c * local[..., 1]
    return np.stack([x, y], axis=-1)


@dataclass(frozen=True, eq=False)
class _Parent:
    """What a model sits in: the world or a model (its frame, scoped name, static flag)."""

    frame: np.ndarray  # 4x4, in the world
    scope: str  # "" for the world, else the model's scoped name ("outer::inner")
    frame_name: str  # "world", or the model's name: what a child's pose may be relative to
    static: bool


WORLD = _Parent(np.eye(4), "", "world", False)


@dataclass
class _Walk:
    """One pass over a world: the shapes found so far and the warnings."""

    models: tuple[Path, ...]
    z_range: tuple[float, float]
    boxes: list[tuple[float, float, float, float, float]] = field(default_factory=list)
    cylinders: list[tuple[float, float, float]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    def children(self, elem: ET.Element, parent: _Parent, file: Path) -> None:
        """The models, includes and actors directly inside a world or a model (read from file)."""
        for child in elem:
            if child.tag == "model":
                self.model(child, parent, file, (child, file))
            elif child.tag == "include":
                self.include(child, parent, file)
            elif child.tag == "actor":
                self.warnings.append(f"actor '{child.get('name')}' moves: skipped")

    def model(
        self,
        elem: ET.Element,
        parent: _Parent,
        file: Path,
        posed: tuple[ET.Element, Path],
        name: str | None = None,
        static: bool | None = None,
    ) -> None:
        """A model read from file; ``posed`` holds its ``<pose>`` (the model, or an include)."""
        name = name or elem.get("name") or "?"
        full = f"{parent.scope}::{name}" if parent.scope else name
        if static is None:
            static = _bool(elem.findtext("static"), file, f"model {full} static")
        if not (parent.static or static):
            self.warnings.append(f"model '{full}' is not static (a robot, or it moves): skipped")
            return
        frames = ("world", "") if parent is WORLD else (parent.frame_name, "__model__", "")
        pose = self.pose(posed[0], frames, f"model '{full}'", posed[1])
        if pose is None:
            return
        here = _Parent(parent.frame @ pose, full, name, True)
        for link in elem.findall("link"):
            self.link(link, here, file)
        self.children(elem, here, file)

    def include(self, inc: ET.Element, parent: _Parent, file: Path) -> None:
        """An ``<include>``: the model its uri names, with its name, pose and static overrides."""
        uri = (inc.findtext("uri") or "").strip()
        found = self.model_file(uri, file.parent)
        model = None if found is None else _parse(found).find("model")
        if found is None or model is None:
            if uri.rstrip("/") not in STOCK_INCLUDES:
                folders = ", ".join(str(d) for d in self.models) or "none given"
                what = "not found" if found is None else f"{found} holds no <model>"
                self.warnings.append(f"include '{uri}' {what} (model folders: {folders}): skipped")
            return
        static = inc.findtext("static")
        self.model(
            model,
            parent,
            found,
            (inc, file) if inc.find("pose") is not None else (model, found),
            name=(inc.findtext("name") or "").strip() or None,
            static=None if static is None else _bool(static, file, f"include {uri} static"),
        )

    def link(self, link: ET.Element, model: _Parent, file: Path) -> None:
        where = f"model '{model.scope}' link '{link.get('name')}'"
        pose = self.pose(link, (model.frame_name, "__model__", ""), where, file)
        if pose is None:
            return
        here = model.frame @ pose
        for col in link.findall("collision"):
            at = f"{where} collision '{col.get('name')}'"
            pose = self.pose(col, (str(link.get("name")), ""), at, file)
            if pose is not None:
                self.collision(col, here @ pose, at, model.scope, file)

    def collision(
        self, col: ET.Element, frame: np.ndarray, where: str, model_name: str, file: Path
    ) -> None:
        geometry = col.find("geometry")
        shape = None if geometry is None or len(geometry) == 0 else geometry[0]
        if shape is None or shape.tag == "empty":
            return

        def numbers(tag: str, count: int, default: str | None = None) -> list[float]:
            text = shape.findtext(tag, default)
            return _floats(text, count, file, f"{where} {shape.tag} {tag}")

        if shape.tag == "box":
            self.box(frame, numbers("size", 3), where)
        elif shape.tag == "cylinder":
            self.cylinder(frame, numbers("radius", 1)[0], numbers("length", 1)[0], where)
        elif not (
            shape.tag == "plane" and _is_ground(numbers("normal", 3, "0 0 1"), frame, model_name)
        ):
            self.warnings.append(f"{where}: {shape.tag} geometry skipped ({UNSUPPORTED})")

    def box(self, frame: np.ndarray, size: list[float], where: str) -> None:
        rotation = frame[:3, :3]
        up = int(np.argmax(np.abs(rotation[2])))  # the box axis nearest the vertical
        if abs(rotation[2, up]) < math.cos(TILT_TOLERANCE):
            self.warnings.append(
                f"{where}: a tilted box (its footprint is not a rectangle): skipped"
            )
            return
        i, j = (axis for axis in range(3) if axis != up)
        z = frame[2, 3]
        if self.meets(z - size[up] / 2, z + size[up] / 2, where):
            yaw = _half_turn(math.atan2(rotation[1, i], rotation[0, i]))
            self.boxes.append((frame[0, 3], frame[1, 3], size[i], size[j], yaw))

    def cylinder(self, frame: np.ndarray, radius: float, length: float, where: str) -> None:
        if abs(frame[2, 2]) < math.cos(TILT_TOLERANCE):
            self.warnings.append(f"{where}: a cylinder that does not stand upright: skipped")
            return
        z = frame[2, 3]
        if self.meets(z - length / 2, z + length / 2, where):
            self.cylinders.append((frame[0, 3], frame[1, 3], radius))

    def meets(self, low: float, high: float, where: str) -> bool:
        """Whether [low, high] overlaps z_range; a warning says where it is if not."""
        z_low, z_high = self.z_range
        side = "below" if high <= z_low else "above" if low >= z_high else None
        if side is not None:
            self.warnings.append(
                f"{where}: z {low:.3g} to {high:.3g} m, {side} the robot's heights "
                f"{z_low:g} to {z_high:g} m: skipped"
            )
        return side is None

    def pose(
        self, elem: ET.Element, parents: Iterable[str], where: str, file: Path
    ) -> np.ndarray | None:
        """The 4x4 transform of ``elem``'s ``<pose>`` in its parent frame (None: skipped)."""
        pose = elem.find("pose")
        if pose is None:
            return np.eye(4)
        relative_to = pose.get("relative_to", pose.get("frame", ""))
        if relative_to not in parents:
            self.warnings.append(
                f"{where}: a pose relative to '{relative_to}', not its parent: skipped"
            )
            return None
        return _transform(pose, file, f"{where} pose")

    def model_file(self, uri: str, base: Path) -> Path | None:
        """The SDF file an include's uri names, or None."""
        if uri.startswith("model://"):
            name = uri.removeprefix("model://").strip("/").split("/")[0]
            candidates = [folder / name for folder in self.models]
        elif "://" in uri and not uri.startswith("file://"):
            return None  # Fuel and other servers: nothing to fetch here
        else:
            candidates = [base / uri.removeprefix("file://")] if uri else []
        for candidate in candidates:
            file = candidate if candidate.is_file() else _model_dir_file(candidate)
            if file is not None:
                return file
        return None


def _model_dir_file(folder: Path) -> Path | None:
    """A model folder's SDF: its model.config's ``<sdf>`` (the newest version), or model.sdf."""
    config = folder / "model.config"
    if config.is_file():
        entries = _parse(config).findall("sdf")
        entries.sort(key=lambda e: _version(e.get("version", "")), reverse=True)
        for entry in entries:
            file = folder / (entry.text or "").strip()
            if file.is_file():
                return file
    file = folder / "model.sdf"
    return file if file.is_file() else None


def _version(text: str) -> tuple[int, ...]:
    return tuple(int(p) for p in text.split(".") if p.isdigit())


def _parse(path: Path) -> ET.Element:
    if not path.is_file():
        raise InputError(path, None, "an existing SDF world file (not found)")
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as err:
        raise InputError(path, None, f"well-formed XML ({err})") from None


def _transform(pose: ET.Element, source: Path, key: str) -> np.ndarray:
    """SDF pose text as a 4x4 transform: ``x y z roll pitch yaw`` or ``x y z qx qy qz qw``."""
    quaternion = pose.get("rotation_format", "euler_rpy") == "quat_xyzw"
    values = (pose.text or "").split()
    if not values:
        return np.eye(4)
    v = _floats(pose.text, 7 if quaternion else 6, source, key)
    out = np.eye(4)
    out[:3, 3] = v[:3]
    if quaternion:
        out[:3, :3] = _quaternion_matrix(*v[3:])
    else:
        angles = [math.radians(a) for a in v[3:]] if pose.get("degrees") == "true" else v[3:]
        out[:3, :3] = _rpy_matrix(*angles)
    return out


def _rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rz(yaw) Ry(pitch) Rx(roll): SDF's (and ROS's) fixed-axis roll, pitch, yaw."""
    cr, sr, cp, sp, cy, sy = (f(a) for a in (roll, pitch, yaw) for f in (math.cos, math.sin))
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _quaternion_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _is_ground(normal: list[float], frame: np.ndarray, model_name: str) -> bool:
    """The usual ground plane: a plane of a model named ground_plane, or facing up at z = 0."""
    if model_name.split("::")[-1] == "ground_plane":
        return True
    up = frame[:3, :3] @ np.array(normal)
    up /= np.linalg.norm(up)
    return bool(up[2] > math.cos(TILT_TOLERANCE) and abs(frame[2, 3]) < 1e-9)


def _floats(text: str | None, count: int, source: Path, key: str) -> list[float]:
    try:
        values = [float(v) for v in (text or "").split()]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise InputError(source, key, f"{count} number{'s' * (count > 1)} (got {text!r})")
    return values


def _bool(text: str | None, source: Path, key: str) -> bool:
    value = (text or "false").strip().lower()
    if value not in ("true", "1", "false", "0"):
        raise InputError(source, key, f"true or false (got {text!r})")
    return value in ("true", "1")


def _half_turn(angle: float) -> float:
    """An angle brought into (-pi/2, pi/2]: a rectangle turned by pi is the same rectangle."""
    angle = math.remainder(angle, math.pi)
    return math.pi / 2 if angle == -math.pi / 2 else angle


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a
