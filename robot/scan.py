"""Any ``sensor_msgs/LaserScan`` turned into the agent's beam ranges (the node and replay use this).

The rule. Agent beam ``k`` points ``beam_angles[k]`` rad counterclockwise from straight ahead.
Its range is the smallest *valid* range among the scan's samples that lie in the beam's sector,
``|wrap(sample angle - beam angle)| <= sector / 2`` (up to 1e-6 rad); a beam with no valid
sample in its sector reads ``inf``, no return (so does a beam outside a limited field of view).

- The sector defaults to one sample spacing of the scan, ``|angle_increment|``: the sample
  nearest the beam direction (both neighbours, and the nearer range, when the beam falls
  halfway between two). That is the single ray the simulator casts: a 360-sample LDS-01 scan
  gives 24 beams at 15 degrees exactly as the agent saw them in training. A wider sector, e.g.
  the agent's beam spacing ``2 pi / n_beams``, pools every sample in between: it sees thin
  obstacles that one ray misses, at the price of a picture the agent did not train on.
- Sample ``i`` points at ``angle_min + i * angle_increment`` (any start, either sign of the
  increment, any count); ``angle_max`` is not used, since drivers disagree on it (the LDS-01
  reports 2 pi for 360 samples of 1 degree).
- Valid: finite, ``> 0`` and within ``[range_min, range_max]`` of the message. ``-inf`` (REP 117:
  closer than range_min) reads ``range_min``. Everything else (``+inf``: no return, NaN, 0: the
  "invalid" many drivers report, readings outside the limits) is no return.

The sensor is assumed at the robot's centre with its x axis straight ahead, as in the simulator;
one turned by ``yaw`` (``Decider(scan_yaw=...)``) gets ``beam_angles - yaw``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

ANGLE_TOLERANCE = 1e-6  # rad


@dataclass(frozen=True)
class Scan:
    """The fields of a ``sensor_msgs/LaserScan`` that matter (rad, m)."""

    ranges: np.ndarray
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float

    @classmethod
    def from_msg(cls, msg: Any) -> Scan:
        """From a LaserScan message of rclpy or rosbags (same field names); checks the fields."""
        scan = cls(
            np.asarray(msg.ranges, dtype=np.float64),
            float(msg.angle_min),
            float(msg.angle_increment),
            float(msg.range_min),
            float(msg.range_max),
        )
        scan.check()
        return scan

    def check(self) -> None:
        """Raise ValueError for a scan no beam can be read from."""
        if self.ranges.ndim != 1 or not len(self.ranges):
            raise ValueError(f"a scan needs at least one range (got shape {self.ranges.shape})")
        if not (math.isfinite(self.angle_min) and math.isfinite(self.angle_increment)):
            raise ValueError(
                f"angle_min and angle_increment must be finite (got {self.angle_min}, "
                f"{self.angle_increment})"
            )
        if self.angle_increment == 0 and len(self.ranges) > 1:
            raise ValueError(f"angle_increment is 0 for {len(self.ranges)} samples")
        if not (self.range_min >= 0 and self.range_max > self.range_min):
            raise ValueError(
                f"expected 0 <= range_min < range_max (got {self.range_min}, {self.range_max})"
            )


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return np.mod(np.asarray(a) + np.pi, 2.0 * np.pi) - np.pi


def beam_ranges(scan: Scan, beam_angles: np.ndarray, sector: float | None = None) -> np.ndarray:
    """Range (m) of every agent beam, ``inf`` for no return, by the rule of the module docstring.

    ``sector``: the angular width (rad) pooled around each beam; default ``|angle_increment|``.
    """
    width = abs(scan.angle_increment) if sector is None else sector
    beams = tuple(float(a) for a in beam_angles)
    inside = sector_mask(scan.angle_min, scan.angle_increment, len(scan.ranges), width, beams)
    return np.where(inside, sample_ranges(scan)[None, :], np.inf).min(axis=1)


def sample_ranges(scan: Scan) -> np.ndarray:
    """Range (m) of every sample of the scan, ``inf`` where it is not valid (the rule of the
    module docstring): the full-resolution scan, as the occupancy map takes it."""
    r = scan.ranges
    valid = np.isfinite(r) & (r > 0) & (r >= scan.range_min) & (r <= scan.range_max)
    values = np.where(valid, r, np.inf)
    values[r == -np.inf] = scan.range_min
    return values


def sample_angles(angle_min: float, angle_increment: float, n: int) -> np.ndarray:
    """Direction (rad, from straight ahead) of each of the ``n`` samples of a scan."""
    return angle_min + angle_increment * np.arange(n)


@functools.lru_cache(maxsize=16)
def sector_mask(
    angle_min: float, angle_increment: float, n: int, width: float, beam_angles: tuple[float, ...]
) -> np.ndarray:
    """(n_beams, n) whether sample i lies in the sector of beam k (cached: a sensor's layout
    rarely changes from one scan to the next)."""
    angles = sample_angles(angle_min, angle_increment, n)
    offset = np.abs(wrap_angle(angles[None, :] - np.asarray(beam_angles)[:, None]))
    mask = offset <= 0.5 * width + ANGLE_TOLERANCE
    mask.flags.writeable = False
    return mask
