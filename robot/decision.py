"""The robot's decision logic, free of ROS: latest scan + odometry + goal -> action and twist.

The ROS 2 node (:mod:`robot.node`), bag replay (:mod:`robot.replay`) and the tests drive the same
:class:`Decider`; it is the one place where the robot builds the agent's observation (through
``sim.observation``, the code the simulator uses).

With the map planner (``nav.planner: map`` in the policy's training config, or ``planner="map"``)
it builds an occupancy map from every full-resolution scan at the odometry pose with the
simulator's navigator (:class:`nav.navigator.MapNavigator`, imported only then: it needs the
navdoe package, not just an export's runtime folder), and the policy sees the waypoint in place
of the goal. The robot knows no arena: the map spans the square around the start and the goal,
``map_margin`` metres beyond them (:func:`nav.navigator.square_extent`), and starts afresh when
the goal or the scanner's layout changes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from robot.frames import Pose, goal_in_robot_frame
from robot.metadata import PolicyMetadata
from robot.numpy_policy import NumpyPolicy
from robot.scan import Scan, beam_ranges, sample_angles, sample_ranges
from sim import observation

STOP = -1
"""The action of a stop (zero twist): no goal, missing or stale inputs, or the goal reached."""
PLANNERS = ("none", "map")
MAP_MARGIN = 2.0
"""m: how far the robot's map reaches beyond the square around its start and goal."""


@dataclass(frozen=True)
class Decision:
    """One control period's command: ``action`` indexes the policy's action table (or is STOP),
    ``v`` (m/s) and ``w`` (rad/s) are the twist to publish, ``reason`` says why
    (``"policy"``, ``"goal"``, ``"no goal"``, ``"no odometry"``, ``"stale odometry"``,
    ``"no scan"``, ``"stale scan"``), ``observation`` what the policy saw (None on a stop),
    ``waypoint`` the point it was sent toward in place of the goal (map planner only)."""

    action: int
    v: float
    w: float
    reason: str
    observation: np.ndarray | None = None
    waypoint: tuple[float, float] | None = None


class Decider:
    """Feed it messages as they arrive (:meth:`on_scan`, :meth:`on_odometry`, :meth:`set_goal`);
    :meth:`decide` gives the command of a control period.

    It stops the robot while there is no goal, no odometry or no scan, when the latest scan or
    odometry is more than ``stale_periods`` control periods old, and within ``goal_tolerance``
    of the goal. Twists are clamped to the policy's velocity limits, or to ``v_max``/``w_max``
    where these are lower. ``sector`` (rad) is the angular width pooled around each beam
    (:func:`robot.scan.beam_ranges`). Times are in seconds on any one clock. ``planner``:
    ``"none"`` or ``"map"`` (default: the policy's training config's ``nav.planner``, ``"none"``
    if it has none); its other ``nav`` settings configure the map. ``scan_yaw`` (rad): the
    scanner's x axis, counterclockwise from the robot's straight ahead (a scanner mounted
    backwards: pi), for the policy's beams and the map alike.
    """

    def __init__(
        self,
        policy: NumpyPolicy,
        meta: PolicyMetadata,
        goal: tuple[float, float] | None = None,
        sector: float | None = None,
        v_max: float | None = None,
        w_max: float | None = None,
        stale_periods: float = 2.0,
        planner: str | None = None,
        map_margin: float = MAP_MARGIN,
        scan_yaw: float = 0.0,
    ) -> None:
        if policy.sizes != meta.layers:
            raise ValueError(
                f"policy layers {policy.sizes} differ from the metadata's {meta.layers}"
            )
        settings = dict(meta.training.get("nav") or {})
        self.planner = planner or settings.get("planner", "none")
        if self.planner not in PLANNERS:
            raise ValueError(f"planner must be one of {', '.join(PLANNERS)} (got {planner!r})")
        if self.planner == "map":
            try:
                from nav.config import NavConfig
            except ImportError as err:
                raise ImportError(
                    f"the map planner needs the navdoe package (nav/) installed ({err})"
                ) from err
            self.nav_config = NavConfig.model_validate({**settings, "planner": "map"})
        self.map_margin = map_margin
        self.navigator: Any = None  # the MapNavigator of the current goal, once there is one
        self._navigator_key: tuple[Any, ...] | None = None
        self.policy, self.meta, self.sector = policy, meta, sector
        self.v_max = meta.v_max if v_max is None else min(meta.v_max, v_max)
        self.w_max = meta.w_max if w_max is None else min(meta.w_max, w_max)
        self.stale_after = stale_periods * meta.control_period
        self.goal = goal
        self.scan_yaw = scan_yaw
        self._beam_angles = np.asarray(meta.beam_angles, dtype=np.float64) - scan_yaw
        self._scan: tuple[Scan, float] | None = None
        self._pose: tuple[Pose, float] | None = None

    def set_goal(self, goal: tuple[float, float] | None) -> None:
        """The goal ``(x, y)`` in the odometry frame, or None (stop)."""
        self.goal = goal

    def on_scan(self, scan: Scan, t: float) -> None:
        """The latest LaserScan, received at time ``t``."""
        self._scan = (scan, t)

    def on_odometry(self, pose: Pose, t: float) -> None:
        """The latest odometry pose, received at time ``t``."""
        self._pose = (pose, t)

    def twist(self, action: int) -> tuple[float, float]:
        """``(v, w)`` of an action, clamped to the velocity limits; STOP gives zero."""
        if action == STOP:
            return 0.0, 0.0
        v, w = self.meta.actions[action]
        return float(np.clip(v, -self.v_max, self.v_max)), float(
            np.clip(w, -self.w_max, self.w_max)
        )

    def observation(self, target: tuple[float, float] | None = None) -> np.ndarray:
        """The agent's observation from the latest scan, pose and goal (all must be there), with
        ``target`` (a waypoint) in place of the goal if given."""
        assert self._scan is not None and self._pose is not None and self.goal is not None
        m = self.meta
        distance, bearing = goal_in_robot_frame(self._pose[0], target or self.goal)
        ranges = beam_ranges(self._scan[0], self._beam_angles, self.sector)
        return observation.build(
            ranges, distance, bearing, m.range_min, m.range_max, m.goal_distance_max
        )

    def decide(self, now: float) -> Decision:
        """The command for the control period that starts at ``now``."""
        reason = self._stop_reason(now)
        if reason is not None:
            return Decision(STOP, 0.0, 0.0, reason)
        waypoint = self.plan() if self.planner == "map" else None
        obs = self.observation(waypoint)
        action = int(self.policy.act(obs))
        return Decision(action, *self.twist(action), "policy", obs, waypoint)

    def plan(self) -> tuple[float, float]:
        """Add the latest scan to the map at the latest pose, replan if need be; the waypoint."""
        assert self._scan is not None and self._pose is not None and self.goal is not None
        scan, pose, goal = self._scan[0], self._pose[0], self.goal
        key = (goal, scan.angle_min, scan.angle_increment, len(scan.ranges))
        fresh = key != self._navigator_key
        if fresh:
            from nav.navigator import MapNavigator, square_extent

            self.navigator = MapNavigator(
                self.nav_config,
                1,
                square_extent(pose[:2], goal, self.map_margin),
                goal,
                sample_angles(*key[1:]) + self.scan_yaw,
                self.meta.range_max,
                self.meta.robot_radius,
                walls=False,
            )
            self._navigator_key = key
        waypoint = self.navigator.update(
            np.array([pose]), sample_ranges(scan)[None], np.array([fresh])
        )
        return float(waypoint[0, 0]), float(waypoint[0, 1])

    def _stop_reason(self, now: float) -> str | None:
        if self.goal is None:
            return "no goal"
        if self._pose is None:
            return "no odometry"
        if now - self._pose[1] > self.stale_after:
            return "stale odometry"
        if goal_in_robot_frame(self._pose[0], self.goal)[0] < self.meta.goal_tolerance:
            return "goal"
        if self._scan is None:
            return "no scan"
        if now - self._scan[1] > self.stale_after:
            return "stale scan"
        return None
