"""``doe robot record``: roll a policy out in the simulator and write the ROS 2 bag a TurtleBot3
would have recorded.

Topics, all stamped (header and bag time) at ``k * dt`` for state ``k`` of the episode:

- ``/scan`` sensor_msgs/LaserScan as the LDS-01 publishes it: 360 samples from angle 0 in
  steps of 2 pi / 360, 0.12-3.5 m (the policy's LiDAR limits), ``inf`` for no return; closer
  than range_min reads range_min, as the agent sees it. Frame ``base_scan``, at the robot centre.
- ``/odom`` nav_msgs/Odometry ``odom -> base_footprint``: the simulator's pose (the odometry
  frame is the scenario's frame) and the twist driven over the last period.
- ``/tf`` tf2_msgs/TFMessage ``odom -> base_footprint`` (the same pose); ``/tf_static``
  ``base_footprint -> base_scan`` once.
- ``/goal_pose`` geometry_msgs/PoseStamped in ``odom``, once at time 0.
- ``/cmd_vel`` geometry_msgs/Twist: the policy's command at every state, zero at the last one
  (the episode has ended: goal, collision or step limit).

The policy acts on the simulator's own observation; the LiDAR noise is off, so the recorded
scans are exactly what it saw (``doe robot replay`` of the bag gives the same actions).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from navdoe.errors import InputError
from robot import bags
from robot.decision import STOP, Decider
from robot.export import load_policy_folder
from robot.metadata import PolicyMetadata
from sim import EnvConfig, NavEnv, RewardConfig, lidar
from sim.outcome import outcome_name

LDS_SAMPLES = 360
LDS_SCAN_TIME = 0.2  # s, one turn of the LDS-01 at 5 Hz
LIDAR_HEIGHT = 0.172  # m, base_footprint -> base_scan on a TurtleBot3 Burger
ODOM_FRAME, BASE_FRAME, SCAN_FRAME = "odom", "base_footprint", "base_scan"
TOPICS = {
    "/scan": bags.LASER_SCAN,
    "/odom": bags.ODOMETRY,
    "/tf": bags.TF_MESSAGE,
    "/tf_static": bags.TF_MESSAGE,
    "/goal_pose": bags.POSE_STAMPED,
    "/cmd_vel": bags.TWIST,
}
ProgressFn = Callable[[str, int, int], None]


@dataclass(frozen=True)
class RecordResult:
    """What was recorded: ``actions`` (T,) of the T steps, ``poses`` (T + 1, 3) of the states."""

    path: Path
    scenario: str
    outcome: str
    actions: np.ndarray
    poses: np.ndarray


def env_config(meta: PolicyMetadata, source: str | Path, max_steps: int | None = None) -> EnvConfig:
    """The simulator settings the policy was trained with, from the scenario's start pose,
    without LiDAR noise, with an optional step limit."""
    env = meta.training.get("env")
    if not isinstance(env, dict):
        raise InputError(
            source,
            "training.env",
            "the simulator settings of the training run "
            "(export the policy from its `doe train` folder)",
        )
    config = EnvConfig.model_validate(env)
    lid = config.lidar.model_copy(update={"noise_std": 0.0})
    update = {
        "random_start": False,
        "lidar": lid,
        **({"max_steps": max_steps} if max_steps else {}),
    }
    return config.model_copy(update=update)


def lds_ranges(raw: np.ndarray, range_min: float, range_max: float) -> np.ndarray:
    """Simulated LiDAR distances as the LDS-01 driver reports them: inf for no return."""
    return np.where(raw >= range_max, np.inf, np.maximum(raw, range_min)).astype(np.float32)


def record(
    policy_path: str | Path,
    out: str | Path,
    scenario: str | None = None,
    storage: str = "mcap",
    seed: int = 0,
    max_steps: int | None = None,
    progress: ProgressFn | None = None,
) -> RecordResult:
    """Roll the policy out for one episode (``env.reset(seed=seed)``) and write the bag ``out``."""
    bags.check_new_bag(out)
    bags.check_storage(storage)
    policy, meta = load_policy_folder(policy_path)
    config = env_config(meta, policy_path, max_steps)
    scenario = scenario or meta.training.get("scenario", {}).get("eval", "test")
    env = NavEnv(scenario, config, RewardConfig.model_validate(meta.training.get("reward") or {}))
    decider = Decider(policy, meta)
    obs, _ = env.reset(seed=seed)
    world, dt = env.worlds, config.dt
    goal = tuple(float(g) for g in world.scenario.goal)
    actions, poses, v, w = [], [], 0.0, 0.0
    with bags.new_bag(out, storage) as writer:
        conns = {
            name: writer.add_connection(name, msgtype, typestore=bags.typestore())
            for name, msgtype in TOPICS.items()
        }

        def write(topic: str, stamp: int, msg: object) -> None:
            writer.write(conns[topic], stamp, bags.typestore().serialize_cdr(msg, TOPICS[topic]))

        write(
            "/tf_static",
            0,
            bags.tf_message(0, BASE_FRAME, SCAN_FRAME, (0.0, 0.0, 0.0), LIDAR_HEIGHT),
        )
        write("/goal_pose", 0, bags.pose_stamped(0, ODOM_FRAME, *goal))
        ended = False
        for k in range(config.max_steps + 1):
            stamp = round(k * dt * 1e9)
            pose = world.robot_pose[0]
            poses.append(pose)
            xyt = (float(pose[0]), float(pose[1]), float(pose[2]))
            write("/odom", stamp, bags.odometry(stamp, ODOM_FRAME, BASE_FRAME, xyt, v, w))
            write("/tf", stamp, bags.tf_message(stamp, ODOM_FRAME, BASE_FRAME, xyt))
            write("/scan", stamp, _scan_message(env, stamp, meta))
            action = STOP if ended else int(policy.act(obs))
            v, w = decider.twist(action)
            write("/cmd_vel", stamp, bags.twist(v, w))
            if ended:
                if progress:
                    progress("record", k, k)
                break
            actions.append(action)
            obs, _, terminated, truncated, info = env.step(action)
            ended = terminated or truncated
            if progress:
                progress("record", k + 1, config.max_steps)
    outcome = outcome_name(info["goal"], info["collision"])
    return RecordResult(Path(out), str(scenario), outcome, np.array(actions), np.array(poses))


def _scan_message(env: NavEnv, stamp: int, meta: PolicyMetadata) -> object:
    """The 360-sample LDS-01 scan at the robot's pose now."""
    world, sc = env.worlds, env.worlds.scenario
    pose = world.robot_pose
    raw = lidar.scan(
        pose[:, :2],
        pose[:, 2],
        LDS_SAMPLES,
        sc.geometry,
        world.obstacle_positions,
        sc.moving.radii,
        meta.range_max,
    )[0]
    inc = 2.0 * np.pi / LDS_SAMPLES
    return bags.laser_scan(
        stamp,
        SCAN_FRAME,
        lds_ranges(raw, meta.range_min, meta.range_max),
        0.0,
        2.0 * np.pi,
        inc,
        meta.range_min,
        meta.range_max,
        LDS_SCAN_TIME,
    )
