"""The single-world gymnasium environment ``navdoe/Nav-v0``, over the core of the batched one."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sim.config import RewardConfig
from sim.env_base import (
    ConfigArg,
    WorldsEnv,
    env_config,
    observation_space,
    reward_configs,
    step_info,
)
from sim.scenario import Scenario
from sim.world import Worlds


class NavEnv(WorldsEnv, gym.Env):
    """One TurtleBot3 world: LiDAR + goal observation (``sim.observation``), discrete (v, w).

    ``step`` returns the weighted reward (``sim.reward``) and an ``info`` with ``reward_parts``
    (5,), ``collision``, ``goal``, ``episode_steps`` and ``episode_path_length``. The episode
    terminates at the goal or on a collision and is truncated at ``config.max_steps``.
    ``config`` (an ``EnvConfig`` or a dict of its fields) and ``reward`` (a ``RewardConfig`` or
    a dict) default to the study's problem (``sim.config``). ``reset(seed=s)`` keys the world's
    random stream from ``s``, as world 0 of a ``BatchedNavEnv`` seeded ``s``.
    ``render_mode="rgb_array"`` draws the world with ``sim.render``. The arrays of
    :class:`~sim.env_base.WorldsEnv` (``robot_pose``, ``predict_obstacles``, ...) have a
    world axis of length 1; ``world_view()`` gives world 0's without it.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(
        self,
        scenario: str | Scenario = "train",
        config: ConfigArg = None,
        reward: RewardConfig | dict[str, Any] | None = None,
        render_mode: str | None = None,
    ) -> None:
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None")
        self.worlds = Worlds(scenario, 1, env_config(config), reward_configs(reward))
        self._seeded = False
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.worlds.config.dt}
        self.observation_space = observation_space(self.worlds.config)
        self.action_space = spaces.Discrete(len(self.worlds.action_table))
        self._trail: list[np.ndarray] = []

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        if seed is not None or not self._seeded:  # unseeded: from gymnasium's entropy
            self.worlds.seed(seed if seed is not None else int(self.np_random.integers(2**63)))
            self._seeded = True
        obs = self.worlds.reset()[0]
        self._trail = [self.worlds.robot_pose[0, :2]]
        return obs, {}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict]:
        res = self.worlds.step(np.array([action]))
        self._trail.append(self.worlds.robot_pose[0, :2])
        info = {k: v[0] if v.ndim > 1 else v[0].item() for k, v in step_info(res).items()}
        return (
            res.obs[0],
            float(res.reward[0]),
            bool(res.terminated[0]),
            bool(res.truncated[0]),
            info,
        )

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        from sim import render

        w = self.worlds
        return render.frame(
            w.scenario,
            w.robot_pose[0],
            w.obstacle_positions[0],
            np.array(self._trail),
            w.ranges[0],
            robot_radius=w.config.robot.radius,
            goal_radius=w.config.goal_radius,
        )

    def _own_state(self) -> dict[str, Any]:
        return {"trail": [p.copy() for p in self._trail], "seeded": self._seeded}

    def _load_own_state(self, state: dict[str, Any]) -> None:
        self._trail = [p.copy() for p in state["trail"]]
        self._seeded = state["seeded"]
