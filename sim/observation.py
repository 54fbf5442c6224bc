"""The agent's observation, built from raw sensor quantities (the same function runs on the robot).

Layout of one observation, float32, length ``n_beams + 3``:

=================  ===========================================================================
index              value
=================  ===========================================================================
0 .. n_beams-1     LiDAR range of beam i / range_max, in [range_min / range_max, 1]; beam i
                   points ``2 pi i / n_beams`` rad counterclockwise from straight ahead; a beam
                   with no return within range (inf, NaN or beyond range_max) reads 1.0.
n_beams            goal distance / goal_distance_max, clipped to [0, 1]
n_beams + 1        sin(goal bearing)  } bearing: angle of the goal in the robot frame,
n_beams + 2        cos(goal bearing)  } counterclockwise from straight ahead (rad)
=================  ===========================================================================
"""

from __future__ import annotations

import numpy as np


def clip_ranges(ranges: np.ndarray, range_min: float, range_max: float) -> np.ndarray:
    """Sensor readings (m): no return (inf, NaN, > range_max) reads range_max, and anything
    closer than range_min reads range_min."""
    out = np.fmin(np.asarray(ranges, dtype=np.float32), np.float32(range_max))
    return np.maximum(out, np.float32(range_min), out=out)


def build(
    ranges: np.ndarray,
    goal_distance: np.ndarray | float,
    goal_bearing: np.ndarray | float,
    range_min: float,
    range_max: float,
    goal_distance_max: float,
) -> np.ndarray:
    """Observations (N, n_beams + 3) from ranges (N, n_beams) in metres, goal distance (N,) in
    metres and goal bearing (N,) in radians; one scan (n_beams,) gives one (n_beams + 3,) row."""
    ranges = np.asarray(ranges)
    single = ranges.ndim == 1
    readings = clip_ranges(np.atleast_2d(ranges), range_min, range_max)
    obs = from_readings(
        readings,
        np.reshape(goal_distance, -1),
        np.reshape(goal_bearing, -1),
        range_max,
        goal_distance_max,
    )
    return obs[0] if single else obs


def from_readings(
    readings: np.ndarray,
    goal_distance: np.ndarray,
    goal_bearing: np.ndarray,
    range_max: float,
    goal_distance_max: float,
) -> np.ndarray:
    """:func:`build` for readings already clipped by :func:`clip_ranges` (N, n_beams)."""
    n, beams = readings.shape
    obs = np.empty((n, beams + 3), dtype=np.float32)
    np.divide(readings, np.float32(range_max), out=obs[:, :beams])
    bearing = np.asarray(goal_bearing, dtype=np.float64)
    obs[:, beams] = np.minimum(np.asarray(goal_distance, dtype=np.float64) / goal_distance_max, 1.0)
    obs[:, beams + 1] = np.sin(bearing)
    obs[:, beams + 2] = np.cos(bearing)
    return obs
