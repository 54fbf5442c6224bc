"""How the agent gets its worlds: a factory with the signature of ``sim.BatchedNavEnv``'s blocks."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import sim
from sim.config import EnvConfig, RewardConfig

EnvFactory = Callable[[str, int, EnvConfig, Sequence[RewardConfig], Sequence[int]], Any]
"""``(scenario, num_envs, env_config, rewards, seeds) -> vector env`` with the contract of
``sim.BatchedNavEnv``: ``len(seeds)`` blocks of ``num_envs`` worlds each, block ``b`` rewarded by
``rewards[b]`` and seeded by ``seeds[b]``, and behaving as an env of its own (what lets a pack's
agents step as one batch with results independent of their mates). ``get_state(worlds)`` and
``set_state(state, worlds)`` take a slice of worlds (one agent's block)."""


def batched_env(
    scenario: str,
    num_envs: int,
    config: EnvConfig,
    rewards: Sequence[RewardConfig],
    seeds: Sequence[int],
) -> Any:
    """``sim.BatchedNavEnv`` with ``len(seeds)`` blocks of ``num_envs`` worlds of ``scenario``."""
    return sim.BatchedNavEnv(
        scenario, num_envs * len(seeds), config=config, reward=list(rewards), seed=list(seeds)
    )
