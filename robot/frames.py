"""Planar poses from ROS messages (rclpy and rosbags messages alike), their composition; the goal
seen by the robot.

A pose is ``(x, y, yaw)`` in the odometry frame (m, m, rad counterclockwise, REP-103).
"""

from __future__ import annotations

import math
from typing import Any

Pose = tuple[float, float, float]


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Rotation about z (rad) of a unit quaternion."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    """``(x, y, z, w)`` of a rotation by ``yaw`` about z."""
    return 0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)


def pose_from_odometry(msg: Any) -> Pose:
    """The robot's pose from a ``nav_msgs/Odometry``."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    return float(p.x), float(p.y), yaw_from_quaternion(q.x, q.y, q.z, q.w)


def point_from_pose_stamped(msg: Any) -> tuple[float, float]:
    """``(x, y)`` of a ``geometry_msgs/PoseStamped`` (a goal)."""
    return float(msg.pose.position.x), float(msg.pose.position.y)


def goal_in_robot_frame(pose: Pose, goal: tuple[float, float]) -> tuple[float, float]:
    """Distance (m) and bearing (rad, counterclockwise from straight ahead) of ``goal`` seen from
    ``pose``, computed as the simulator does."""
    dx, dy = goal[0] - pose[0], goal[1] - pose[1]
    return math.hypot(dx, dy), math.atan2(dy, dx) - pose[2]


def compose(a: Pose, b: Pose) -> Pose:
    """The pose ``b``, given in the frame of pose ``a``, in the frame ``a`` is given in."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], a[2] + b[2]


def relative(a: Pose, b: Pose) -> Pose:
    """The pose ``b`` in the frame of pose ``a`` (both in one frame; its yaw in (-pi, pi]):
    ``compose(a, relative(a, b))`` is ``b``."""
    c, s = math.cos(a[2]), math.sin(a[2])
    dx, dy, turn = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    return c * dx + s * dy, -s * dx + c * dy, math.atan2(math.sin(turn), math.cos(turn))
