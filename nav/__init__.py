"""Navigation over an online map: the occupancy grid a robot builds from its own LiDAR and
odometry, a global planner over it, and a navigator that hands the local policy a waypoint.

Layer: between ``sim`` (which it reads: scans, poses, scenario extents) and ``agent`` (whose
policies it wraps).
"""

from nav.config import NavConfig
from nav.navigator import MapNavigator, Navigator, navigated, square_extent
from nav.occupancy import OccupancyMap
from nav.planner import GridGraph, free_space_cost, shortest_path_length

__all__ = [
    "GridGraph",
    "MapNavigator",
    "NavConfig",
    "Navigator",
    "OccupancyMap",
    "free_space_cost",
    "navigated",
    "shortest_path_length",
    "square_extent",
]
