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

With the collision shield (``nav.shield: true`` in the training config, or ``shield=True``) the
greedy action passes the simulator's shield (:func:`agent.shield.shielded`, imported only then,
like the map planner): of the actions whose arc, held ``nav.shield_horizon`` seconds at the
clamped twist, keeps clear of every point of the full-resolution scan (at its own angles, turned
by ``scan_yaw``; points at or beyond the policy's ``range_max`` count as no return), the one the
policy ranks highest. ``Decision.shielded`` says when that replaced the greedy action. With
``nav.foresight`` (the default) the arcs are checked against where the scan's points will be,
their motion tracked from the scan of the decision before at its odometry pose
(:class:`nav.scan_motion.ScanMotion`), as in the simulator.

With ``scan_match`` the odometry is corrected by matching each scan to the one before
(:class:`robot.scan_match.ScanMatcher`, imported only then: it needs scipy): the goal, the map,
the shield's foresight and the goal check all use the corrected pose (``Decision.pose``).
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
    """One control period's command: ``action`` indexes the policy's action table followed by
    the shield's two turns in place and its back-up (``sim.kinematics.shield_motions``), or is
    STOP; ``v`` (m/s) and ``w`` (rad/s) are the twist to publish, ``reason`` says why
    (``"policy"``, ``"goal"``, ``"no goal"``, ``"no odometry"``, ``"stale odometry"``,
    ``"no scan"``, ``"stale scan"``), ``observation`` what the policy saw (None on a stop),
    ``waypoint`` the point it was sent toward in place of the goal (map planner only),
    ``shielded`` whether the collision shield replaced the policy's greedy action, ``pose`` the
    robot's pose it was made at (scan-matched with ``scan_match``; None without odometry)."""

    action: int
    v: float
    w: float
    reason: str
    observation: np.ndarray | None = None
    waypoint: tuple[float, float] | None = None
    shielded: bool = False
    pose: Pose | None = None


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
    backwards: pi), for the policy's beams, the map and the shield alike. ``shield``: whether the
    collision shield vets the policy's actions (default: the training config's ``nav.shield``).
    ``scan_match``: whether the odometry is corrected by matching each scan to the one before.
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
        shield: bool | None = None,
        scan_match: bool = False,
    ) -> None:
        if policy.sizes != meta.layers:
            raise ValueError(
                f"policy layers {policy.sizes} differ from the metadata's {meta.layers}"
            )
        settings = dict(meta.training.get("nav") or {})
        self.planner = planner or settings.get("planner", "none")
        if self.planner not in PLANNERS:
            raise ValueError(f"planner must be one of {', '.join(PLANNERS)} (got {planner!r})")
        self.policy, self.meta, self.sector = policy, meta, sector
        self.v_max = meta.v_max if v_max is None else min(meta.v_max, v_max)
        self.w_max = meta.w_max if w_max is None else min(meta.w_max, w_max)
        self.stale_after = stale_periods * meta.control_period
        self.goal = goal
        self.scan_yaw = scan_yaw
        self._beam_angles = np.asarray(meta.beam_angles, dtype=np.float64) - scan_yaw
        self.map_margin = map_margin
        self.navigator: Any = None  # the MapNavigator of the current goal, once there is one
        self._navigator_key: tuple[Any, ...] | None = None
        self.shield = bool(settings.get("shield", False)) if shield is None else shield
        self.shield_arcs: Any = None  # agent.shield.ScanArcs of the clamped twists, if shielded
        self._motions: list[tuple[float, float]] = []  # the shield's turns in place, back-up
        if self.planner == "map" or self.shield:
            try:
                from agent.shield import SHIELD_SAMPLES, ScanArcs
                from nav.config import NavConfig
            except ImportError as err:
                raise ImportError(
                    "the map planner and the collision shield need the navdoe package (nav/, "
                    "agent/) installed, not just an export's runtime/ (or turn them off: "
                    f"planner none, shield false) ({err})"
                ) from err
            self.nav_config = NavConfig.model_validate(
                {**settings, "planner": self.planner, "shield": self.shield}
            )
            if self.shield:
                from sim.kinematics import shield_motions

                self._motions = [(float(v), float(w)) for v, w in shield_motions(meta.actions)]
                twists = [self.twist(a) for a in range(len(meta.actions))]
                self.shield_arcs = ScanArcs(
                    twists, meta.robot_radius, meta.range_max, self.nav_config.shield_horizon,
                    SHIELD_SAMPLES,
                )
        self._scan: tuple[Scan, float] | None = None
        self._pose: tuple[Pose, float] | None = None
        self._motion: Any = None  # nav.scan_motion.ScanMotion of the shield's foresight
        self.matcher: Any = None  # robot.scan_match.ScanMatcher, with scan_match
        self._matched: tuple[Scan, float] | None = None  # the scan the matcher saw last
        if scan_match:
            try:
                from robot.scan_match import ScanMatcher
            except ImportError as err:
                raise ImportError(
                    "scan matching needs the navdoe package (scipy) installed, not just an "
                    f"export's runtime/ (or turn it off) ({err})"
                ) from err
            self.matcher = ScanMatcher()

    def set_goal(self, goal: tuple[float, float] | None) -> None:
        """The goal ``(x, y)`` in the odometry frame, or None (stop)."""
        self.goal = goal

    def on_scan(self, scan: Scan, t: float) -> None:
        """The latest LaserScan, received at time ``t``."""
        self._scan = (scan, t)

    def on_odometry(self, pose: Pose, t: float) -> None:
        """The latest odometry pose, received at time ``t``."""
        self._pose = (pose, t)

    def pose(self) -> Pose:
        """The latest odometry pose (there must be one), corrected by the scan matcher if there
        is one."""
        assert self._pose is not None
        return self._pose[0] if self.matcher is None else self.matcher.pose(self._pose[0])

    def _match_scan(self) -> None:
        """Match the latest scan, if the matcher has not seen it, at the latest odometry pose."""
        if self.matcher is None or self._scan is None or self._pose is None:
            return
        if self._matched is self._scan:
            return
        scan = self._scan[0]
        angles = sample_angles(scan.angle_min, scan.angle_increment, len(scan.ranges))
        self.matcher.update(self._pose[0], sample_ranges(scan), angles + self.scan_yaw)
        self._matched = self._scan

    def twist(self, action: int) -> tuple[float, float]:
        """``(v, w)`` of an action (the policy's, or one of the shield's motions after them),
        clamped to the velocity limits; STOP gives zero."""
        if action == STOP:
            return 0.0, 0.0
        n = len(self.meta.actions)
        v, w = self.meta.actions[action] if action < n else self._motions[action - n]
        return float(np.clip(v, -self.v_max, self.v_max)), float(
            np.clip(w, -self.w_max, self.w_max)
        )

    def observation(self, target: tuple[float, float] | None = None) -> np.ndarray:
        """The agent's observation from the latest scan, pose and goal (all must be there), with
        ``target`` (a waypoint) in place of the goal if given."""
        assert self._scan is not None and self._pose is not None and self.goal is not None
        m = self.meta
        distance, bearing = goal_in_robot_frame(self.pose(), target or self.goal)
        ranges = beam_ranges(self._scan[0], self._beam_angles, self.sector)
        return observation.build(
            ranges, distance, bearing, m.range_min, m.range_max, m.goal_distance_max
        )

    def decide(self, now: float) -> Decision:
        """The command for the control period that starts at ``now``."""
        self._match_scan()
        reason = self._stop_reason(now)
        if reason is not None:
            if self._motion is not None:  # the next scan has no previous one to compare with
                self._motion.forget(np.array([0]))
            pose = None if self._pose is None else self.pose()
            return Decision(STOP, 0.0, 0.0, reason, pose=pose)
        waypoint = self.plan() if self.planner == "map" else None
        obs = self.observation(waypoint)
        q = self.policy.q_values(obs)
        greedy = action = int(np.argmax(q))
        if self.shield:
            from agent.shield import shielded

            ranges, angles = self.shield_scan()
            velocity = self.scan_motion(ranges, angles) if self.nav_config.foresight else None
            action = int(shielded(self.shield_arcs, q[None], ranges, angles, velocity)[0])
        return Decision(
            action, *self.twist(action), "policy", obs, waypoint, shielded=action != greedy,
            pose=self.pose(),
        )

    def shield_scan(self) -> tuple[np.ndarray, np.ndarray]:
        """The latest scan as the shield sees it: its ranges (1, n) (m, inf: no return) and their
        angles (n,) in the robot's frame (rad counterclockwise from straight ahead)."""
        assert self._scan is not None
        scan = self._scan[0]
        angles = sample_angles(scan.angle_min, scan.angle_increment, len(scan.ranges))
        return sample_ranges(scan)[None], angles + self.scan_yaw

    def scan_motion(self, ranges: np.ndarray, angles: np.ndarray) -> np.ndarray:
        """Velocities (1, n, 2) (m/s, robot frame) of the points of the shield's scan, from the
        scan of the decision before at its odometry pose (``nav.foresight``:
        :class:`nav.scan_motion.ScanMotion`, one control period apart)."""
        from nav.scan_motion import ScanMotion

        assert self._pose is not None
        if self._motion is None or not np.array_equal(self._motion.angles, angles):
            self._motion = ScanMotion(1, angles, self.meta.range_max, self.meta.control_period)
        return self._motion.update(np.array([0]), np.array([self.pose()]), ranges)

    def plan(self) -> tuple[float, float]:
        """Add the latest scan to the map at the latest pose, replan if need be; the waypoint."""
        assert self._scan is not None and self._pose is not None and self.goal is not None
        scan, pose, goal = self._scan[0], self.pose(), self.goal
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
        if goal_in_robot_frame(self.pose(), self.goal)[0] < self.meta.goal_tolerance:
            return "goal"
        if self._scan is None:
            return "no scan"
        if now - self._scan[1] > self.stale_after:
            return "stale scan"
        return None
