"""The ROS 2 node that drives a TurtleBot3 with an exported policy.

Subscribes to ``/scan`` (sensor_msgs/LaserScan, sensor-data QoS), ``/odom`` (nav_msgs/Odometry)
and ``/goal_pose`` (geometry_msgs/PoseStamped, in the odometry frame), and publishes
``/cmd_vel`` (geometry_msgs/Twist) once per control period of the policy. The decisions are
:class:`robot.decision.Decider`'s: it stops the robot (zero twist) without a goal, without
odometry or scans, when they go stale and at the goal; the node also stops it on shutdown.

Run it on the robot from an export folder (``doe robot export``)::

    PYTHONPATH=EXPORT/runtime python3 -m robot.node --ros-args -p goal_x:=1.5 -p goal_y:=0.5

Parameters (``PARAMETERS``): ``policy`` (export folder; default: the folder above ``runtime/``),
``goal_x``/``goal_y`` (m in the odometry frame; NaN: wait for ``/goal_pose``), the topics
``scan_topic``, ``odom_topic``, ``cmd_vel_topic``, ``goal_topic``, ``odom_frame``,
``sector_deg`` (angle pooled around each beam, 0: one scan sample), ``max_linear``/``max_angular``
(lower the policy's limits; 0: the policy's), ``stale_periods`` (default 2), ``planner``
(``none`` | ``map``; empty: the policy's ``nav.planner``; ``map`` builds a map from /scan at the
/odom poses and sends the policy waypoints: it needs the navdoe package on the robot, not just
``runtime/``), ``map_margin`` (m beyond the square around the start and the goal the map
spans, default 2), ``scan_yaw_deg`` (the scanner's x axis from the robot's straight ahead,
180 for one mounted backwards; default 0) and ``shield`` (``true`` | ``false``; empty: the
policy's ``nav.shield``; ``true`` puts the simulator's collision shield between the policy and
/cmd_vel, which needs the navdoe package too, and logs when it overrides the policy) and
``scan_match`` (true: the /odom pose corrected by matching each scan to the one before,
:mod:`robot.scan_match`; needs the navdoe package; default false).

rclpy is imported only in :func:`main`, so this module and its tests need no ROS.
"""

from __future__ import annotations

import math
import signal
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from navdoe.errors import InputError
from robot.decision import MAP_MARGIN, PLANNERS, Decider
from robot.frames import point_from_pose_stamped, pose_from_odometry
from robot.metadata import METADATA_FILE, PolicyMetadata
from robot.numpy_policy import NumpyPolicy, load_export
from robot.scan import Scan

NODE_NAME = "navdoe_navigator"
PARAMETERS: dict[str, Any] = {
    "policy": "",
    "goal_x": math.nan,
    "goal_y": math.nan,
    "scan_topic": "/scan",
    "odom_topic": "/odom",
    "cmd_vel_topic": "/cmd_vel",
    "goal_topic": "/goal_pose",
    "odom_frame": "odom",
    "sector_deg": 0.0,
    "max_linear": 0.0,
    "max_angular": 0.0,
    "stale_periods": 2.0,
    "planner": "",
    "map_margin": MAP_MARGIN,
    "scan_yaw_deg": 0.0,
    "shield": "",
    "scan_match": False,
}
SHIELD_VALUES = {"": None, "true": True, "false": False}
SOURCE = "node parameters"


@dataclass(frozen=True)
class NodeSettings:
    """The node's parameters, checked: ``goal`` None means "wait for the goal topic"; ``sector``
    (rad), ``v_max`` and ``w_max`` None mean the defaults of :class:`~robot.decision.Decider`."""

    policy: Path
    goal: tuple[float, float] | None
    scan_topic: str
    odom_topic: str
    cmd_vel_topic: str
    goal_topic: str
    odom_frame: str
    sector: float | None
    v_max: float | None
    w_max: float | None
    stale_periods: float
    planner: str | None = None
    map_margin: float = MAP_MARGIN
    scan_yaw: float = 0.0
    shield: bool | None = None
    scan_match: bool = False

    @classmethod
    def from_parameters(cls, values: Mapping[str, Any]) -> NodeSettings:
        """Check parameter values (missing ones take ``PARAMETERS``' defaults); InputError names
        the bad one."""
        unknown = sorted(set(values) - set(PARAMETERS))
        if unknown:
            raise InputError(SOURCE, unknown[0], f"one of {', '.join(PARAMETERS)}")
        p = {**PARAMETERS, **values}
        gx, gy = (_number(p, k) for k in ("goal_x", "goal_y"))
        if math.isnan(gx) != math.isnan(gy) or math.isinf(gx) or math.isinf(gy):
            raise InputError(
                SOURCE,
                "goal_x, goal_y",
                f"both finite, or both NaN to wait for the goal topic (got {gx}, {gy})",
            )
        for key in ("sector_deg", "max_linear", "max_angular"):
            if not _number(p, key) >= 0:
                raise InputError(SOURCE, key, f"a number >= 0 (got {p[key]!r})")
        if not _number(p, "stale_periods") > 0:
            raise InputError(
                SOURCE, "stale_periods", f"a positive number (got {p['stale_periods']!r})"
            )
        if p["planner"] not in ("", *PLANNERS):
            raise InputError(
                SOURCE, "planner", f"one of {', '.join(PLANNERS)}, or empty (got {p['planner']!r})"
            )
        if not math.isfinite(_number(p, "scan_yaw_deg")):
            raise InputError(SOURCE, "scan_yaw_deg", f"a finite angle (got {p['scan_yaw_deg']!r})")
        if p["shield"] not in SHIELD_VALUES:
            raise InputError(SOURCE, "shield", f"true, false, or empty (got {p['shield']!r})")
        if not isinstance(p["scan_match"], bool):
            raise InputError(SOURCE, "scan_match", f"true or false (got {p['scan_match']!r})")
        if not _number(p, "map_margin") > 0:
            raise InputError(SOURCE, "map_margin", f"a positive number (got {p['map_margin']!r})")
        return cls(
            policy=Path(p["policy"]) if p["policy"] else default_policy_folder(),
            goal=None if math.isnan(gx) else (gx, gy),
            scan_topic=str(p["scan_topic"]),
            odom_topic=str(p["odom_topic"]),
            cmd_vel_topic=str(p["cmd_vel_topic"]),
            goal_topic=str(p["goal_topic"]),
            odom_frame=str(p["odom_frame"]),
            sector=math.radians(p["sector_deg"]) or None,
            v_max=float(p["max_linear"]) or None,
            w_max=float(p["max_angular"]) or None,
            stale_periods=float(p["stale_periods"]),
            planner=p["planner"] or None,
            map_margin=float(p["map_margin"]),
            scan_yaw=math.radians(_number(p, "scan_yaw_deg")),
            shield=SHIELD_VALUES[p["shield"]],
            scan_match=p["scan_match"],
        )

    def decider(self, policy: NumpyPolicy, meta: PolicyMetadata) -> Decider:
        """The Decider these settings configure."""
        return Decider(
            policy,
            meta,
            self.goal,
            self.sector,
            self.v_max,
            self.w_max,
            self.stale_periods,
            self.planner,
            self.map_margin,
            self.scan_yaw,
            self.shield,
            self.scan_match,
        )


def _number(values: Mapping[str, Any], key: str) -> float:
    value = values[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(SOURCE, key, f"a number (got {value!r})")
    return float(value)


def default_policy_folder() -> Path:
    """The export folder this module was copied into (``EXPORT/runtime/robot/node.py``)."""
    folder = Path(__file__).resolve().parents[2]
    if not (folder / METADATA_FILE).is_file():
        raise InputError(
            SOURCE, "policy", "the folder written by `doe robot export` (set -p policy:=DIR)"
        )
    return folder


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def main(
    argv: Sequence[str] | None = None,
    load: Callable[[Path], tuple[NumpyPolicy, PolicyMetadata]] = load_export,
) -> None:
    """Run the node until shutdown (Ctrl-C); ``argv`` carries the ROS arguments
    (``--ros-args -p goal_x:=1.0 ...``), ``load`` reads the policy folder."""
    try:
        import rclpy
        from rclpy.signals import SignalHandlerOptions
    except ImportError as err:
        raise InputError(
            None,
            "rclpy",
            f"the ROS 2 Python packages: source /opt/ros/humble/setup.bash first ({err})",
        ) from None

    # Ctrl-C and SIGTERM raise KeyboardInterrupt with the context still up, to publish the stop
    rclpy.init(args=[NODE_NAME, *(argv or [])], signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGTERM, _interrupt)
    node = rclpy.create_node(NODE_NAME)
    try:
        _serve(node, load)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _serve(node: Any, load: Callable[[Path], tuple[NumpyPolicy, PolicyMetadata]]) -> None:
    """Wire a Decider to the node's topics and timer and spin until interrupted."""
    import rclpy
    from geometry_msgs.msg import PoseStamped, Twist
    from nav_msgs.msg import Odometry
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import LaserScan

    log, clock = node.get_logger(), node.get_clock()
    settings = NodeSettings.from_parameters(
        {name: node.declare_parameter(name, default).value for name, default in PARAMETERS.items()}
    )
    policy, meta = load(settings.policy)
    decider = settings.decider(policy, meta)
    publisher = node.create_publisher(Twist, settings.cmd_vel_topic, 10)

    def now() -> float:
        return clock.now().nanoseconds * 1e-9

    def publish(v: float, w: float) -> None:
        msg = Twist()
        msg.linear.x, msg.angular.z = v, w
        publisher.publish(msg)

    def on_scan(msg: Any) -> None:
        try:
            decider.on_scan(Scan.from_msg(msg), now())
        except ValueError as err:
            log.warning(f"ignoring a scan: {err}", throttle_duration_sec=5.0)

    def on_goal(msg: Any) -> None:
        if msg.header.frame_id and msg.header.frame_id != settings.odom_frame:
            log.warning(f"goal in frame {msg.header.frame_id!r} taken as {settings.odom_frame!r}")
        goal = point_from_pose_stamped(msg)
        decider.set_goal(goal)
        log.info(f"goal ({goal[0]:.2f}, {goal[1]:.2f})")

    last_reason = [""]

    def tick() -> None:
        decision = decider.decide(now())
        publish(decision.v, decision.w)
        reason = decision.reason + (" (shield override)" if decision.shielded else "")
        if reason != last_reason[0]:
            log.info(f"{reason}: v {decision.v:.2f} m/s, w {decision.w:.2f} rad/s")
            last_reason[0] = reason

    node.create_subscription(LaserScan, settings.scan_topic, on_scan, qos_profile_sensor_data)
    node.create_subscription(
        Odometry,
        settings.odom_topic,
        lambda msg: decider.on_odometry(pose_from_odometry(msg), now()),
        10,
    )
    node.create_subscription(PoseStamped, settings.goal_topic, on_goal, 10)
    node.create_timer(meta.control_period, tick)
    log.info(
        f"policy {settings.policy}: {meta.n_beams} beams, {len(meta.actions)} actions, "
        f"every {meta.control_period} s; goal {settings.goal or 'from ' + settings.goal_topic}"
    )
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        publish(0.0, 0.0)  # stop the robot, whatever ended the spin


if __name__ == "__main__":
    main(sys.argv[1:])
