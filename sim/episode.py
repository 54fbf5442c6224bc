"""Recording one episode of a policy in a :class:`~sim.NavEnv` (for pictures and GIFs)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sim.env import NavEnv
from sim.outcome import outcome_name

Policy = Callable[[np.ndarray], int]


@dataclass(frozen=True)
class Episode:
    """One episode: T steps, T + 1 states (the first is the reset state).

    ``outcome`` is one of ``sim.outcome.OUTCOMES`` (success, collision, timeout).
    """

    poses: np.ndarray  # (T + 1, 3) x, y, theta
    obstacle_positions: np.ndarray  # (T + 1, M, 2)
    ranges: np.ndarray  # (T + 1, B) LiDAR readings (m)
    rewards: np.ndarray  # (T,)
    reward_parts: np.ndarray  # (T, 5)
    outcome: str
    path_length: float


def record_episode(env: NavEnv, policy: Policy, seed: int | None = None) -> Episode:
    """Run ``policy`` (observation -> action) for one episode from ``env.reset(seed=seed)``."""
    obs, _ = env.reset(seed=seed)
    w = env.worlds
    poses, obstacles, ranges = (
        [w.robot_pose[0]],
        [w.obstacle_positions[0].copy()],
        [w.ranges[0].copy()],
    )
    rewards, parts = [], []
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        poses.append(w.robot_pose[0])
        obstacles.append(w.obstacle_positions[0].copy())
        ranges.append(w.ranges[0].copy())
        rewards.append(reward)
        parts.append(info["reward_parts"])
        if terminated or truncated:
            outcome = outcome_name(info["goal"], info["collision"])
            return Episode(
                np.array(poses),
                np.array(obstacles),
                np.array(ranges),
                np.array(rewards),
                np.array(parts),
                outcome,
                info["episode_path_length"],
            )


def toward_goal(env: NavEnv) -> Policy:
    """A blind baseline policy: the action whose turn rate best points the robot at the goal."""
    table, dt = env.action_table, env.config.dt
    speed_bonus = 1e-3 * table[:, 0]

    def policy(obs: np.ndarray) -> int:
        bearing = np.arctan2(obs[-2], obs[-1])
        return int(np.argmin(np.abs(table[:, 1] * dt - bearing) - speed_bonus))

    return policy
