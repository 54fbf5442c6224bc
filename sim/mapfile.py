"""Occupancy maps in the ROS map_server format (a YAML beside a PGM or PNG), read as Nav2 does.

The YAML (as written by Nav2's map_saver, slam_toolbox, Cartographer)::

    image: map.pgm            # relative to the YAML's folder, or absolute
    resolution: 0.05          # m per cell
    origin: [-10.0, -10.0, 0.0]   # map-frame pose of the lower-left corner of the lower-left cell
    negate: 0                 # optional (default 0)
    occupied_thresh: 0.65     # optional (default 0.65)
    free_thresh: 0.25         # optional (default 0.25, map_saver's default)
    mode: trinary             # optional: trinary (default), scale or raw

The pixels are interpreted as nav2_map_server's ``loadMapFromFile`` (src/map_io.cpp, the
GraphicsMagick version of Humble to Jazzy) does; ``_occupancy`` says how. Nav2 requires the two
thresholds in the YAML; here they default to map_saver's ``occupied_thresh_default`` 0.65 and
``free_thresh_default`` 0.25. The map keeps the map frame: a cell (row r from the top of the
image, column c) has its centre at x = origin_x + (c + 0.5) resolution,
y = origin_y + (height - r - 0.5) resolution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from PIL import Image, UnidentifiedImageError
from scipy import ndimage

from navdoe.errors import InputError

OCCUPIED, FREE, UNKNOWN = 1, 0, -1
MODES = ("trinary", "scale", "raw")
DEFAULT_OCCUPIED_THRESH = 0.65
DEFAULT_FREE_THRESH = 0.25
SAVER_PALETTE = frozenset({0.0, 205.0, 254.0, 255.0})  # map_saver's trinary greys (+ white)
SAVER_UNKNOWN = 205.0

_EIGHT = np.ones((3, 3), dtype=bool)  # 8-connectivity for ndimage.label


@dataclass(frozen=True, eq=False)
class MapFile:
    """A map read from a map_server YAML.

    Attributes:
        state: (H, W) int8, 1 occupied, 0 free, -1 unknown; row 0 is the BOTTOM row (y up),
            the image's last row.
        occupancy: (H, W) int8, what Nav2's map_server publishes (nav_msgs/OccupancyGrid data,
            same row order): 100 occupied, 0 free, -1 unknown, and in scale and raw modes the
            values between (a probability in percent), which ``state`` counts as unknown.
        resolution: cell size (m).
        origin: (x, y) of the lower-left corner of the lower-left cell, in the map frame (m).
        source: the YAML file.
        warnings: what the reading changed or doubted, one sentence each.
    """

    state: np.ndarray
    occupancy: np.ndarray
    resolution: float
    origin: tuple[float, float]
    source: Path
    warnings: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class _Params:
    image: Path
    resolution: float
    origin: tuple[float, float]
    negate: bool
    occupied_thresh: float
    free_thresh: float
    mode: str


def read_map(path: str | Path) -> MapFile:
    """Read a map_server YAML and its image with Nav2's semantics; bad input raises InputError."""
    path = Path(path)
    params = _read_params(path)
    shade, alpha = _read_image(params.image)
    state, occupancy = _occupancy(shade, alpha, params)
    warnings: list[str] = []
    if _is_saver_trinary(shade, alpha, params):
        state, occupancy = _saver_unknown(shade, state, occupancy, params, path, warnings)
    return MapFile(
        state=_readonly(state[::-1]),
        occupancy=_readonly(occupancy[::-1]),
        resolution=params.resolution,
        origin=params.origin,
        source=path,
        warnings=warnings,
    )


def cell_centre(mapfile: MapFile, row_from_top: int, col: int) -> tuple[float, float]:
    """The map-frame (x, y) of the centre of the cell at image row ``row_from_top``, ``col``."""
    height = mapfile.state.shape[0]
    x = mapfile.origin[0] + (col + 0.5) * mapfile.resolution
    y = mapfile.origin[1] + (height - row_from_top - 0.5) * mapfile.resolution
    return x, y


def obstacles(
    mapfile: MapFile, unknown: Literal["occupied", "free"] = "occupied", min_blob: int = 0
) -> np.ndarray:
    """(H, W) bool obstacle mask, row 0 at the bottom, as ``mapfile.state``.

    Occupied cells are obstacles, and unknown cells too unless ``unknown="free"``. Specks are
    judged among the map's occupied cells alone, before unknown cells are added: a group of
    fewer than ``min_blob`` 8-connected occupied cells is dropped (its cells become free), so
    scan noise goes but an unknown region stays an obstacle whatever its size.
    """
    if unknown not in ("occupied", "free"):
        raise ValueError(f"unknown must be 'occupied' or 'free', not {unknown!r}")
    if min_blob < 0:
        raise ValueError(f"min_blob must be >= 0, not {min_blob}")
    mask = mapfile.state == OCCUPIED
    if min_blob > 1:
        labels, _ = ndimage.label(mask, structure=_EIGHT)
        sizes = np.bincount(labels.ravel())
        mask = sizes[labels] >= min_blob
        mask[labels == 0] = False
    if unknown == "occupied":
        mask |= mapfile.state == UNKNOWN
    return mask


def crop(mapfile: MapFile, mask: np.ndarray) -> tuple[tuple[float, float], np.ndarray]:
    """The smallest window holding every free cell, framed by a ring of obstacle cells.

    A free cell is one the map knows free (``state == 0``) and ``mask`` (from ``obstacles``)
    leaves free. The window is that bounding box grown by one cell on each side (beyond the map
    if it must) and its outer ring is set to obstacle, so that the world is closed. Returns the
    window's lower-left corner in the map frame and its (h, w) bool mask, row 0 at the bottom.
    """
    free = (mapfile.state == FREE) & ~mask
    rows, cols = np.nonzero(free)
    if rows.size == 0:
        raise InputError(mapfile.source, None, "a map with at least one free cell (found none)")
    r0, r1, c0, c1 = rows.min(), rows.max(), cols.min(), cols.max()
    window = np.ones((r1 - r0 + 3, c1 - c0 + 3), dtype=bool)
    window[1:-1, 1:-1] = mask[r0 : r1 + 1, c0 : c1 + 1]
    res = mapfile.resolution
    origin = (mapfile.origin[0] + (c0 - 1) * res, mapfile.origin[1] + (r0 - 1) * res)
    return origin, window


def _read_params(path: Path) -> _Params:
    if not path.is_file():
        raise InputError(path, None, "an existing map YAML file (not found)")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as err:
        raise InputError(path, None, f"valid YAML ({' '.join(str(err).split())})") from None
    if not isinstance(data, dict):
        raise InputError(
            path, None, "a map_server YAML mapping with the keys image, resolution, origin"
        )
    image = data.get("image")
    if not isinstance(image, str) or not image:
        raise InputError(path, "image", "the file name of the map's PGM or PNG image")
    resolution = _number(data, "resolution", path, None, "a cell size in metres above 0")
    if resolution <= 0:
        raise InputError(path, "resolution", f"a cell size in metres above 0 (got {resolution})")
    occupied = _number(data, "occupied_thresh", path, DEFAULT_OCCUPIED_THRESH, "a number in [0, 1]")
    free = _number(data, "free_thresh", path, DEFAULT_FREE_THRESH, "a number in [0, 1]")
    for key, value in (("occupied_thresh", occupied), ("free_thresh", free)):
        if not 0.0 <= value <= 1.0:
            raise InputError(path, key, f"a number in [0, 1] (got {value})")
    if free >= occupied:
        raise InputError(
            path, "free_thresh", f"a number below occupied_thresh {occupied} (got {free})"
        )
    mode = data.get("mode", "trinary")
    if mode not in MODES:
        raise InputError(path, "mode", f"one of {', '.join(MODES)} (got {mode!r})")
    negate = data.get("negate", 0)
    if negate not in (0, 1):  # 0, 1, false, true
        raise InputError(path, "negate", f"0 or 1 (got {negate!r})")
    image_path = path.parent / image
    if not image_path.is_file():
        raise InputError(path, "image", f"an existing image file ({image_path} not found)")
    return _Params(image_path, resolution, _origin(data, path), bool(negate), occupied, free, mode)


def _number(data: dict[str, Any], key: str, path: Path, default: float | None, what: str) -> float:
    value = data.get(key, default)
    if value is None:
        raise InputError(path, key, f"{what} (missing)")
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(path, key, f"{what} (got {value!r})")
    return float(value)


def _origin(data: dict[str, Any], path: Path) -> tuple[float, float]:
    origin = data.get("origin")
    expected = "[x, y, yaw], the map-frame pose of the lower-left corner (m, rad)"
    if (
        not isinstance(origin, list)
        or len(origin) != 3
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in origin)
    ):
        raise InputError(path, "origin", f"{expected} (got {origin!r})")
    if abs(origin[2]) > 1e-9:
        raise InputError(
            path,
            "origin",
            f"a yaw of 0 (got {origin[2]}): rotated maps are not supported, and Nav2's "
            "costmaps ignore the yaw too; rotate the image instead",
        )
    return float(origin[0]), float(origin[1])


def _read_image(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """The image as (H, W, C) colour channels and (H, W) alpha or None, both on 0-255."""
    expected = "a greyscale or RGB(A) PGM/PNG map image"
    try:
        with Image.open(path) as img:
            if getattr(img, "n_frames", 1) != 1:
                raise InputError(path, "image", f"{expected} (it has several frames)")
            pixels = _pixels(img)
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as err:
        raise InputError(path, "image", f"{expected} ({' '.join(str(err).split())})") from None
    if pixels is None:
        raise InputError(path, "image", f"{expected} (not a grey or colour image)")
    if pixels.ndim == 2:
        return pixels[:, :, None], None
    channels = pixels.shape[2]
    if channels in (2, 4):
        return pixels[:, :, :-1], pixels[:, :, -1]
    return pixels, None


def _pixels(img: Image.Image) -> np.ndarray | None:
    """The pixel values as float on 0-255 (16-bit images scaled), or None for other modes."""
    if img.mode in ("I", "I;16", "I;16B", "I;16L", "I;16N"):
        return np.asarray(img, dtype=np.float64) / 257.0
    if img.mode == "P":
        img = img.convert("RGBA" if "transparency" in img.info else "RGB")
    elif img.mode in ("1", "PA", "La", "RGBa"):
        img = img.convert({"1": "L", "PA": "RGBA", "La": "LA", "RGBa": "RGBA"}[img.mode])
    if img.mode not in ("L", "LA", "RGB", "RGBA"):
        return None
    return np.asarray(img, dtype=np.float64)


def _occupancy(
    colour: np.ndarray, alpha: np.ndarray | None, params: _Params
) -> tuple[np.ndarray, np.ndarray]:
    """Nav2's loadMapFromFile, per pixel, image row order: (state, occupancy).

    Followed from nav2_map_server/src/map_io.cpp (ros-navigation/navigation2): the shade is
    the mean of R, G, B (a grey pixel counts three times), in trinary mode with the alpha
    channel (opacity, 255 = opaque) averaged in when the image has one; occupancy
    p = 1 - shade, or shade with negate. trinary: p > occupied_thresh occupied (100),
    p < free_thresh free (0), else unknown (-1). scale: a pixel that is not fully opaque is
    unknown, else as trinary, but p between the thresholds becomes
    rint((p - free) / (occupied - free) * 100). raw: round(shade * 255) in [0, 100] is the
    value itself, anything else (e.g. 255) unknown; negate does not apply. ``state`` applies
    the thresholds to p (raw: to value / 100): between them, unknown.
    """
    rgb_sum = colour.sum(axis=2) * (3 / colour.shape[2])
    if params.mode == "raw":
        value = np.floor(rgb_sum / 3 + 0.5)
        known = value <= 100
        occupancy = np.where(known, value, UNKNOWN).astype(np.int8)
        state = _threshold(value / 100, params)
        state[~known] = UNKNOWN
        return state, occupancy
    if params.mode == "trinary" and alpha is not None:
        shade = (rgb_sum + alpha) / 4 / 255
    else:
        shade = rgb_sum / 3 / 255
    p = shade if params.negate else 1.0 - shade
    state = _threshold(p, params)
    occupancy = np.select([state == OCCUPIED, state == FREE], [100, 0], UNKNOWN).astype(np.int8)
    if params.mode == "scale":
        between = state == UNKNOWN
        span = params.occupied_thresh - params.free_thresh
        occupancy[between] = np.rint((p[between] - params.free_thresh) / span * 100)
        if alpha is not None:
            state[alpha < 255] = UNKNOWN
            occupancy[alpha < 255] = UNKNOWN
    return state, occupancy


def _threshold(p: np.ndarray, params: _Params) -> np.ndarray:
    state = np.full(p.shape, UNKNOWN, dtype=np.int8)
    state[p > params.occupied_thresh] = OCCUPIED
    state[p < params.free_thresh] = FREE
    return state


def _is_saver_trinary(colour: np.ndarray, alpha: np.ndarray | None, params: _Params) -> bool:
    """Whether the image is map_saver's trinary output: greys among 0, 205, 254 (and 255)."""
    if params.mode != "trinary" or params.negate or alpha is not None:
        return False
    if colour.shape[2] == 3 and not (colour == colour[:, :, :1]).all():
        return False
    levels = set(np.unique(colour[:, :, 0]).tolist())
    return SAVER_UNKNOWN in levels and levels <= SAVER_PALETTE


def _saver_unknown(
    colour: np.ndarray,
    state: np.ndarray,
    occupancy: np.ndarray,
    params: _Params,
    path: Path,
    warnings: list[str],
) -> tuple[np.ndarray, np.ndarray]:
    """Grey 205 is map_saver's unknown, whatever the thresholds say (noted in ``warnings``).

    Nav2 Humble's map_saver writes free_thresh 0.25 beside its unknown grey 205, whose
    p = 50/255 = 0.196 falls below it: read plainly, every unknown cell would be free.
    """
    grey = colour[:, :, 0] == SAVER_UNKNOWN
    plain = int(state[grey][0])
    if plain != UNKNOWN:
        as_what = "free" if plain == FREE else "occupied"
        warnings.append(
            f"{path}: {int(grey.sum())} cells of grey 205, map_saver's 'unknown', would read "
            f"{as_what} with free_thresh {params.free_thresh} and occupied_thresh "
            f"{params.occupied_thresh} (p = 50/255 = 0.196); they are read as unknown (the "
            "Nav2 Humble map_saver writes free_thresh 0.25; 0.196 keeps them unknown)"
        )
    state, occupancy = state.copy(), occupancy.copy()
    state[grey] = UNKNOWN
    occupancy[grey] = UNKNOWN
    return state, occupancy


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a
