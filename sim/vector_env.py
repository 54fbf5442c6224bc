"""The batched environment: N worlds in one gymnasium ``VectorEnv`` with same-step autoreset."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from sim.env_base import (
    ConfigArg,
    RewardArg,
    WorldsEnv,
    env_config,
    observation_space,
    reward_configs,
    step_info,
)
from sim.scenario import Scenario
from sim.world import Worlds


class BatchedNavEnv(WorldsEnv, VectorEnv):
    """N worlds of one scenario stepped at once (the vector entry point of ``navdoe/Nav-v0``).

    Every world draws from its own random stream, keyed by the seed and its index
    (``sim.streams``): world i behaves the same whatever worlds are stepped beside it. ``seed``
    and ``reward`` may also be sequences of A seeds and A reward configs: the worlds then form
    A blocks of ``num_envs / A``, and block a behaves exactly as an env of its own with
    ``seed[a]`` and ``reward[a]`` (a pack of agents with different reward weights in one batch).

    ``step`` resets ended worlds in the same call (``AutoresetMode.SAME_STEP``): the returned
    observation of such a world is its next episode's first, and ``info`` holds

    - ``reward_parts`` (N, 5) float64: r1..r5 unweighted (``sim.reward``); the reward is
      ``reward_parts @ (a1..a5) + collision_penalty * collision``;
    - ``collision``, ``goal`` (N,) bool: how episodes ended (``sim.outcome``);
    - ``final_obs`` (N, obs_dim) float32 and its mask ``_final_obs`` (N,): the last observation
      of the episodes that ended this step (valid where ``terminated | truncated``);
    - ``episode_steps`` (N,) int and ``episode_path_length`` (N,) float (m): the running
      episode so far, or for ended worlds the episode that just ended.

    Arrays for renderers and planners (:class:`~sim.env_base.WorldsEnv`, world index first):
    ``robot_pose`` (N, 3), ``obstacle_positions``, ``obstacle_velocities`` (N, M, 2),
    ``obstacle_radii`` (M,), ``static_segments`` (S, 4), ``ranges`` (N, B);
    ``predict_obstacles(horizon)`` and ``world_view(i)`` give planners the future and one
    world's picture.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self,
        scenario: str | Scenario = "train",
        num_envs: int = 1,
        config: ConfigArg = None,
        reward: RewardArg = None,
        seed: int | Sequence[int] | None = None,
    ) -> None:
        self.worlds = Worlds(scenario, num_envs, env_config(config), reward_configs(reward), seed)
        self.num_envs = num_envs
        self.single_observation_space = observation_space(self.worlds.config)
        self.single_action_space = spaces.Discrete(len(self.worlds.action_table))
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._ready = False

    def reset(
        self, *, seed: int | Sequence[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict]:
        """Start new episodes in every world; ``seed`` (one, or one per block) reseeds the
        worlds' streams."""
        super().reset(seed=None if seed is None else int(np.atleast_1d(seed)[0]))
        if seed is not None:
            self.worlds.seed(seed)
        self._ready = True
        return self.worlds.reset(), {}

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        """Step every world by one control period; worlds whose episode ended start a new one."""
        if not self._ready:
            raise RuntimeError("call reset() before step()")
        res = self.worlds.step(actions, autoreset=True)
        info: dict[str, np.ndarray] = {
            **step_info(res),
            "final_obs": res.obs,
            "_final_obs": res.terminated | res.truncated,
        }
        obs = res.obs.copy()
        obs[res.reset_idx] = res.reset_obs
        return obs, res.reward, res.terminated, res.truncated, info

    def keep(self, rows: np.ndarray) -> None:
        """Go on with worlds ``rows`` alone (``Worlds.keep``): world ``rows[j]`` becomes world
        ``j``; the env has ``len(rows)`` worlds from now on."""
        self.worlds.keep(rows)
        self.num_envs = self.worlds.num_envs
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

    def _own_state(self) -> dict[str, Any]:
        return {"ready": self._ready}

    def _load_own_state(self, state: dict[str, Any]) -> None:
        self._ready = state["ready"]
