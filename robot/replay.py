"""``doe robot replay``: run a policy on the scans of a recorded ROS 1 or ROS 2 bag.

Every LaserScan becomes one decision of :class:`robot.decision.Decider` (the node's code), at the
scan's bag time, with

- the pose of the latest odometry message at or before it (none yet: a stop, "no odometry");
  a bag without odometry is replayed with the robot fixed at the origin of the odometry frame,
  which needs ``goal``;
- the goal: ``goal`` (odometry frame), else the latest ``/goal_pose`` at or before the scan.

Bag times (the recorder's clock, shared by all topics) pair the messages; header stamps are not
used. Where the bag has a ``/cmd_vel`` (Twist or TwistStamped), each scan is compared with the
command nearest to it in time: both twists are mapped to the nearest action of the policy's
table (speeds scaled by the velocity limits; a zero twist is a stop unless the table has one),
and the agreement is the share of scans whose two actions are the same.

With the map planner (``planner="map"``, or a policy trained with ``nav.planner: map``) the
Decider builds its map from the scans at the odometry poses and the policy follows waypoints
(the rows get ``waypoint_x``, ``waypoint_y``); ``map_png`` draws the map it built, the odometry
trajectory, the last plan and the goal. With the collision shield (``shield=True``, or a policy
trained with ``nav.shield: true``) the rows get ``shielded``: whether the shield replaced the
policy's greedy action.
"""

from __future__ import annotations

import contextlib
import dataclasses
import heapq
import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
import pandas as pd
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.interfaces import Connection

from navdoe.atomic import write_with
from navdoe.errors import InputError
from robot import bags
from robot.decision import MAP_MARGIN, PLANNERS, STOP, Decider, Decision
from robot.export import load_policy_folder
from robot.frames import point_from_pose_stamped, pose_from_odometry
from robot.metadata import PolicyMetadata
from robot.scan import Scan

ORIGIN = (0.0, 0.0, 0.0)
ProgressFn = Callable[[str, int, int], None]


@dataclass(frozen=True)
class Agreement:
    """How the policy compares with a bag's recorded commands over ``scans`` scans."""

    scans: int
    share: float  # fraction of scans with the same discrete action
    mean_dv: float  # mean |v_policy - v_recorded| (m/s)
    mean_dw: float  # mean |w_policy - w_recorded| (rad/s)

    def summary(self, topic: str) -> str:
        return (
            f"agreement with {topic}: {self.share:.1%} of {self.scans} scans take the same action; "
            f"mean |dv| {self.mean_dv:.3f} m/s, mean |dw| {self.mean_dw:.3f} rad/s"
        )


@dataclass(frozen=True)
class ReplayResult:
    """One row per scan (``time`` s, ``action``, ``v``, ``w``, ``reason`` and, with recorded
    commands, ``recorded_v``, ``recorded_w``, ``agree``; with the map planner ``waypoint_x``,
    ``waypoint_y``; with the shield ``shielded``), the topics used, the agreement and the map
    planner's navigator."""

    rows: pd.DataFrame
    scan_topic: str
    odom_topic: str | None
    cmd_topic: str | None
    agreement: Agreement | None
    skipped_topics: tuple[str, ...] = ()  # topics left out of the bag copy (unknown types)
    navigator: Any = None  # the map planner's nav.navigator.MapNavigator, at the end


def nearest_action(twists: np.ndarray, meta: PolicyMetadata) -> np.ndarray:
    """Index of the action nearest each twist (N, 2), in speeds scaled by the velocity limits;
    STOP for twists nearer to zero, if the table has no zero action."""
    table = np.asarray(meta.actions, dtype=np.float64)
    has_zero = bool((np.abs(table) < 1e-12).all(axis=1).any())
    candidates = table if has_zero else np.vstack([table, [0.0, 0.0]])
    scale = np.array([meta.v_max, meta.w_max])
    d = (((np.asarray(twists)[:, None, :] - candidates[None]) / scale) ** 2).sum(axis=2)
    index = d.argmin(axis=1)
    return np.where(index == len(table), STOP, index)


def replay(
    bag: str | Path,
    policy_path: str | Path,
    out_csv: str | Path,
    goal: tuple[float, float] | None = None,
    scan_topic: str | None = None,
    odom_topic: str | None = None,
    cmd_topic: str | None = None,
    sector: float | None = None,
    write_bag: str | Path | None = None,
    storage: str = "mcap",
    progress: ProgressFn | None = None,
    planner: str | None = None,
    map_margin: float = MAP_MARGIN,
    map_png: str | Path | None = None,
    scan_yaw: float = 0.0,
    shield: bool | None = None,
    scan_match: bool = False,
) -> ReplayResult:
    """Replay ``bag`` through the policy; write ``out_csv`` and, with ``write_bag``, a ROS 2 copy
    of the bag whose ``/cmd_vel`` is the policy's (the recorded one as ``/cmd_vel_recorded``).
    ``planner`` (``none`` | ``map``; default the policy's ``nav.planner``), ``map_margin`` (m)
    and ``map_png``: see the module docstring; ``scan_yaw`` (rad): the scanner's mounting (see
    :class:`~robot.decision.Decider`); ``shield``: the collision shield on or off (default the
    policy's ``nav.shield``); ``scan_match``: the odometry corrected by matching each scan to
    the one before (the rows get the corrected pose ``x``, ``y``, ``yaw``, and the map's picture
    its trajectory)."""
    if planner is not None and planner not in PLANNERS:
        raise InputError("--planner", None, f"one of {', '.join(PLANNERS)} (got {planner!r})")
    if not map_margin > 0:
        raise InputError("--map-margin", None, f"a positive distance in m (got {map_margin})")
    if write_bag is not None:
        bags.check_new_bag(write_bag, "--write-bag")
        bags.check_storage(storage)
    policy, meta = load_policy_folder(policy_path)
    decider = Decider(
        policy, meta, goal, sector, planner=planner, map_margin=map_margin, scan_yaw=scan_yaw,
        shield=shield, scan_match=scan_match,
    )
    if map_png is not None and decider.planner != "map":
        raise InputError(
            "--map-png", None, "the map planner: --planner map, or a policy trained with it"
        )
    with bags.open_bag(bag) as reader:
        scan_conns, odom_conns, cmd_conns, goal_conns = _pick_topics(
            reader, bag, goal is None, scan_topic, odom_topic, cmd_topic
        )
        odom = _series(reader, bag, odom_conns, pose_from_odometry)
        goals = _series(reader, bag, goal_conns, point_from_pose_stamped) if goal is None else None
        cmds = _series(reader, bag, cmd_conns, bags.twist_of)
        total = sum(c.msgcount for c in scan_conns)
        stamps, decisions = [], []
        for i, (conn, stamp, raw) in enumerate(reader.messages(connections=scan_conns)):
            msg = _deserialize(reader, bag, conn, raw)
            try:
                scan = Scan.from_msg(msg)
            except ValueError as err:
                raise InputError(
                    bag, f"{conn.topic} message {i}", f"a usable LaserScan ({err})"
                ) from None
            decisions.append(_decide(decider, scan, stamp, odom, goals))
            stamps.append(stamp)
            if progress:
                progress("replay", i + 1, total)
        odom_found, cmd_found = (conns[0].topic if conns else None
                                 for conns in (odom_conns, cmd_conns))
        result = _result(np.array(stamps, dtype=np.int64), decisions, cmds, meta,
                         scan_conns[0].topic, odom_found, cmd_found)  # _pick_topics found a scan
        if decider.planner == "map":
            waypoints = np.array([d.waypoint or (np.nan, np.nan) for d in decisions]).reshape(-1, 2)
            result.rows["waypoint_x"], result.rows["waypoint_y"] = waypoints.T
        if decider.shield:
            result.rows["shielded"] = [d.shielded for d in decisions]
        if scan_match:
            nan = (np.nan, np.nan, np.nan)
            poses = np.array([d.pose or nan for d in decisions]).reshape(-1, 3)
            result.rows["x"], result.rows["y"], result.rows["yaw"] = poses.T
        write_with(out_csv, lambda p: result.rows.to_csv(p, index=False))
        if map_png is not None:
            track = [d.pose for d in decisions if d.pose is not None] if scan_match else None
            _map_png(map_png, decider, odom, bag, track)
        result = dataclasses.replace(result, navigator=decider.navigator)
        if write_bag is not None:
            policy_cmds = [(s, d.v, d.w) for s, d in zip(stamps, decisions)]
            skipped = _write_policy_bag(reader, write_bag, storage, policy_cmds, cmd_found)
            result = dataclasses.replace(result, skipped_topics=tuple(skipped))
    return result


def _map_png(
    path: str | Path,
    decider: Decider,
    odom: Series | None,
    bag: str | Path,
    track: list[Any] | None = None,
) -> None:
    """Draw the map the Decider built (see :func:`sim.render.odometry_map_png`) with the
    odometry's trajectory, or the corrected poses ``track``."""
    from sim.render import odometry_map_png

    nav = decider.navigator
    if nav is None:
        raise InputError(bag, "scan", "at least one scan the policy acted on, to build a map")
    poses = np.array(track or (odom[1] if odom is not None else [ORIGIN]))
    source = "scan-matched" if track else "odometry"
    assert decider.goal is not None  # a navigator exists only once a goal was set
    odometry_map_png(
        path,
        nav.map.occupied[0].reshape(nav.graph.shape),
        nav.graph.cell,
        nav.graph.origin,
        poses[:, :2],
        nav.path[0],
        decider.goal,
        f"{Path(bag).name}: map built from the scans at the {source} poses, last plan",
        source,
    )


def _pick_topics(
    reader: AnyReader,
    bag: str | Path,
    need_goal: bool,
    scan_topic: str | None,
    odom_topic: str | None,
    cmd_topic: str | None,
) -> tuple[list[Connection], ...]:
    """The scan, odometry, command and goal connections (the last three may be empty)."""
    scan = bags.find_topic(reader, bag, [bags.LASER_SCAN], "/scan", scan_topic, "--scan-topic")
    if not scan:
        raise InputError(bag, "scan", f"a {bags.LASER_SCAN} topic (found none)")
    odom = bags.find_topic(reader, bag, [bags.ODOMETRY], "/odom", odom_topic, "--odom-topic")
    cmd = bags.find_topic(
        reader, bag, [bags.TWIST, bags.TWIST_STAMPED], "/cmd_vel", cmd_topic, "--cmd-vel-topic"
    )
    goal_pose = ("/goal_pose", bags.POSE_STAMPED)
    goal = [c for c in reader.connections if (c.topic, c.msgtype) == goal_pose]
    if not odom and need_goal:
        raise InputError(
            bag,
            "odometry",
            f"a {bags.ODOMETRY} topic (found none); pass --goal X,Y to replay with the robot "
            "fixed at the origin",
        )
    if not goal and need_goal:
        raise InputError(
            bag,
            "goal",
            f"a /goal_pose topic ({bags.POSE_STAMPED}) (found none); pass --goal X,Y in the "
            "odometry frame",
        )
    return scan, odom, cmd, goal


Series = tuple[np.ndarray, list[Any]]  # bag times (ns), values


def _series(
    reader: AnyReader, bag: str | Path, conns: list[Connection], value: Callable[[Any], Any]
) -> Series | None:
    """Every message of ``conns`` as ``(bag times, value(msg))``; None without connections."""
    if not conns:
        return None
    times, values = [], []
    for c, stamp, raw in reader.messages(connections=conns):
        times.append(stamp)
        values.append(value(_deserialize(reader, bag, c, raw)))
    return np.array(times, dtype=np.int64), values


def _deserialize(reader: AnyReader, bag: str | Path, conn: Any, raw: bytes) -> Any:
    try:
        return reader.deserialize(raw, conn.msgtype)
    except (AnyReaderError, KeyError, ValueError) as err:
        raise InputError(
            bag, conn.topic, f"messages of type {conn.msgtype} rosbags can read ({err})"
        ) from None


def _latest(series: Series | None, stamp: int) -> tuple[Any, int] | None:
    """The value of the latest message at or before ``stamp``, with its time."""
    if series is None:
        return None
    i = int(np.searchsorted(series[0], stamp, side="right")) - 1
    return (series[1][i], int(series[0][i])) if i >= 0 else None


def _decide(
    decider: Decider, scan: Scan, stamp: int, odom: Series | None, goals: Series | None
) -> Decision:
    pose = (ORIGIN, stamp) if odom is None else _latest(odom, stamp)
    if pose is not None:
        decider.on_odometry(pose[0], pose[1] * 1e-9)
    if goals is not None:
        latest = _latest(goals, stamp)
        decider.set_goal(None if latest is None else latest[0])
    decider.on_scan(scan, stamp * 1e-9)
    return decider.decide(stamp * 1e-9)


def _result(
    stamps: np.ndarray,
    decisions: Sequence[Decision],
    cmds: Series | None,
    meta: PolicyMetadata,
    scan_topic: str,
    odom_topic: str | None,
    cmd_topic: str | None,
) -> ReplayResult:
    rows = pd.DataFrame(
        {
            "time": stamps * 1e-9,
            "action": np.array([d.action for d in decisions], dtype=np.int64),
            "v": [d.v for d in decisions],
            "w": [d.w for d in decisions],
            "reason": [d.reason for d in decisions],
        }
    )
    agreement = None
    if cmds is not None and len(cmds[0]) and len(rows):
        recorded = np.array(cmds[1], dtype=np.float64)[_nearest(cmds[0], stamps)]
        rows["recorded_v"], rows["recorded_w"] = recorded[:, 0], recorded[:, 1]
        policy = rows[["v", "w"]].to_numpy()
        rows["agree"] = nearest_action(policy, meta) == nearest_action(recorded, meta)
        dv, dw = np.abs(policy - recorded).mean(axis=0)
        agreement = Agreement(len(rows), float(rows["agree"].mean()), float(dv), float(dw))
    return ReplayResult(rows, scan_topic, odom_topic, cmd_topic, agreement)


def _nearest(times: np.ndarray, stamps: np.ndarray) -> np.ndarray:
    """Index into sorted ``times`` of the time nearest each stamp (the later one on a tie)."""
    after = np.clip(np.searchsorted(times, stamps, side="left"), 0, len(times) - 1)
    before = np.clip(after - 1, 0, len(times) - 1)
    return np.where(np.abs(times[before] - stamps) < np.abs(times[after] - stamps), before, after)


def _write_policy_bag(
    reader: AnyReader,
    out: str | Path,
    storage: str,
    policy_cmds: Sequence[tuple[int, float, float]],
    cmd_topic: str | None,
) -> list[str]:
    """Copy the topics of the open bag into a ROS 2 bag ``out`` (converted from ROS 1 where need
    be), the recorded commands renamed ``/cmd_vel_recorded``, and add the policy's ``/cmd_vel``.
    Returns the topics left out: those whose message types the bag does not define."""
    from rosbags.convert.converter import create_connections_converters

    topic = cmd_topic or "/cmd_vel"
    known = [c for c in reader.connections if c.msgtype in reader.typestore.fielddefs]
    sources = [c._replace(topic=f"{topic}_recorded") if c.topic == topic else c for c in known]
    with bags.new_bag(out, storage) as writer:
        with contextlib.redirect_stdout(io.StringIO()):  # rosbags prints every type it converts
            connmap, convmap = create_connections_converters(sources, None, reader, writer)
        cmd_out = writer.add_connection(topic, bags.TWIST, typestore=bags.typestore())
        commands = ((stamp, None, (v, w)) for stamp, v, w in policy_cmds)
        messages = ((stamp, conn, raw) for conn, stamp, raw in reader.messages(connections=known))
        for stamp, conn, data in heapq.merge(commands, messages, key=lambda m: m[0]):
            if conn is None:
                v, w = cast(tuple[float, float], data)  # a command, not a raw message
                cdr = bags.typestore().serialize_cdr(bags.twist(v, w), bags.TWIST)
                writer.write(cmd_out, stamp, cdr)
            else:
                raw = cast(bytes, data)  # a raw message of the bag
                writer.write(connmap[(conn.id, conn.owner)], stamp, convmap[conn.msgtype](raw))
    return sorted({c.topic for c in reader.connections} - {c.topic for c in known})
