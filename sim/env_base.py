"""What both environments share: config parsing, the observation space, the arrays for renderers
and planners, the step ``info`` and the state for exact resume (:class:`WorldsEnv`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from sim.config import EnvConfig, RewardConfig
from sim.world import StepResult, Worlds, WorldView

ConfigArg = EnvConfig | dict[str, Any] | None
RewardArg = RewardConfig | dict[str, Any] | Sequence[RewardConfig | dict[str, Any]] | None


def observation_space(config: EnvConfig) -> spaces.Box:
    """The observation space of one world (layout in ``sim.observation``)."""
    n = config.lidar.n_beams
    low = np.concatenate([np.zeros(n + 1), [-1.0, -1.0]]).astype(np.float32)
    return spaces.Box(low=low, high=np.ones(n + 3, dtype=np.float32), dtype=np.float32)


def env_config(value: ConfigArg) -> EnvConfig:
    """An ``EnvConfig`` from itself, a dict of its fields, or None (the defaults)."""
    return value if isinstance(value, EnvConfig) else EnvConfig.model_validate(value or {})


def reward_configs(value: RewardArg) -> list[RewardConfig]:
    """The reward config (or one per block of worlds) from configs, dicts of fields, or None."""
    items = value if isinstance(value, Sequence) else [value]
    return [
        v if isinstance(v, RewardConfig) else RewardConfig.model_validate(v or {}) for v in items
    ]


def step_info(res: StepResult) -> dict[str, np.ndarray]:
    """The ``info`` entries of a step that both envs report, one row per world."""
    return {
        "reward_parts": res.reward_parts,
        "collision": res.collision,
        "goal": res.goal,
        "episode_steps": res.episode_steps,
        "episode_path_length": res.episode_path_length,
    }


class WorldsEnv:
    """An env over :class:`~sim.world.Worlds`: settings and arrays for renderers and planners,
    world index first (N = 1 in a ``NavEnv``, so a planner written for the batched env runs on
    it unchanged), and ``get_state``/``set_state``."""

    worlds: Worlds

    scenario = property(lambda self: self.worlds.scenario, doc="The scenario (``sim.Scenario``).")
    config = property(lambda self: self.worlds.config, doc="The ``EnvConfig``.")
    reward_config = property(
        lambda self: self.worlds.reward_config,
        doc="The ``RewardConfig`` (with one per block of worlds: ``worlds.reward_configs``).",
    )
    action_table = property(
        lambda self: self.worlds.action_table, doc="(n_actions, 2) ``v, w`` of each action."
    )
    step_table = property(
        lambda self: self.worlds.step_table,
        doc="(n_actions + 3, 2) ``v, w`` of every action a step takes: the agent's, then the "
        "shield's two turns in place and its back-up.",
    )
    robot_pose = property(
        lambda self: self.worlds.robot_pose, doc="(N, 3) ``x, y, theta`` (a copy)."
    )
    obstacle_positions = property(
        lambda self: self.worlds.obstacle_positions, doc="(N, M, 2) disc centres (m)."
    )
    obstacle_velocities = property(
        lambda self: self.worlds.obstacle_velocities, doc="(N, M, 2) disc velocities (m/s)."
    )
    obstacle_radii = property(
        lambda self: self.worlds.scenario.moving.radii, doc="(M,) disc radii (m)."
    )
    goals = property(lambda self: self.worlds.goals, doc="(N, 2) each world's goal (m).")
    pair = property(
        lambda self: self.worlds.pair, doc="(N,) the scenario's start-goal pair of each world."
    )
    static_segments = property(
        lambda self: self.worlds.static_segments, doc="(S, 4) every static boundary."
    )
    ranges = property(
        lambda self: self.worlds.ranges, doc="(N, B) LiDAR readings of the last observation (m)."
    )
    episode_steps = property(
        lambda self: self.worlds.steps.copy(), doc="(N,) steps of the running episodes."
    )

    def predict_obstacles(self, horizon: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities (N, M, 2) of the moving discs ``horizon`` seconds from now."""
        return self.worlds.predict_obstacles(horizon)

    def world_view(self, i: int = 0) -> WorldView:
        """Everything a privileged planner may know about world ``i`` now."""
        return self.worlds.view(i)

    def get_state(self, worlds: slice = slice(None)) -> dict[str, Any]:
        """A picklable copy of the complete state of ``worlds`` (default: all)."""
        return {"worlds": self.worlds.get_state(worlds), **self._own_state()}

    def set_state(self, state: dict[str, Any], worlds: slice = slice(None)) -> None:
        """Restore :meth:`get_state`'s result (into ``worlds``): stepping on gives a
        bit-identical continuation."""
        self.worlds.set_state(state["worlds"], worlds)
        self._load_own_state(state)

    def _own_state(self) -> dict[str, Any]:
        """The env's state beside its worlds'."""
        return {}

    def _load_own_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`_own_state` gave."""
