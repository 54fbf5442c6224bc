"""Preallocated replay buffer for A agents that collect in lockstep (one slot row per agent)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


class ReplayBuffer:
    """Ring buffer of transitions ``(obs, action, reward, next_obs, done)`` of ``num_agents``.

    A transition is one float32 record ``[obs | next_obs | action | reward | done]`` in ``data``
    ``(A, capacity, 2 D + 3)``, so sampling is one gather; ``obs``, ``next_obs``, ``action``,
    ``reward`` and ``done`` are views of it. Every agent adds the same number of transitions
    per call, so all agents share the write position and size; once full, the oldest rows are
    overwritten. ``done`` marks terminal transitions (goal or collision), whose target is not
    bootstrapped; a truncated episode is not ``done``.
    """

    def __init__(self, num_agents: int, capacity: int, obs_dim: int) -> None:
        self.capacity = capacity
        self.obs_dim = obs_dim
        self.data = np.zeros((num_agents, capacity, 2 * obs_dim + 3), np.float32)
        self.obs, self.next_obs, self.action, self.reward, self.done = self._fields(self.data)
        self.pos = 0
        self.size = 0

    def _fields(self, records: np.ndarray) -> tuple[np.ndarray, ...]:
        d = self.obs_dim
        return (
            records[..., :d],
            records[..., d : 2 * d],
            records[..., 2 * d],
            records[..., 2 * d + 1],
            records[..., 2 * d + 2],
        )

    def add(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        next_obs: np.ndarray,
        done: np.ndarray,
    ) -> None:
        """Append n transitions per agent: obs, next_obs (A, n, D); action, reward, done (A, n)."""
        n = action.shape[1]
        if n > self.capacity:
            raise ValueError(f"cannot add {n} transitions to a buffer of {self.capacity}")
        records = np.concatenate(
            [obs, next_obs, action[..., None], reward[..., None], done[..., None]],
            axis=-1,
            dtype=np.float32,
        )
        self.data[:, (self.pos + np.arange(n)) % self.capacity] = records
        self.pos = (self.pos + n) % self.capacity
        self.size = min(self.size + n, self.capacity)

    def sample(self, rngs: Sequence[np.random.Generator], batch_size: int) -> dict[str, np.ndarray]:
        """Draw ``batch_size`` rows uniformly (with replacement) per agent, ``i`` from ``rngs[i]``.

        Returns float32 arrays ``(A, B, ...)``; ``action`` holds whole numbers.
        """
        idx = np.stack([rng.integers(0, self.size, batch_size) for rng in rngs])
        idx += np.arange(len(rngs))[:, None] * self.capacity
        records = np.take(self.data.reshape(-1, self.data.shape[-1]), idx.ravel(), axis=0)
        records = records.reshape(len(rngs), batch_size, -1)
        return dict(zip(("obs", "next_obs", "action", "reward", "done"), self._fields(records)))

    def agent_state(self, i: int) -> dict[str, Any]:
        """Agent ``i``'s stored rows and the write position (copies, for a checkpoint)."""
        return {
            "data": self.data[i, : self.size].copy(),
            "pos": self.pos,
            "size": self.size,
            "capacity": self.capacity,
        }

    def load_agent_state(self, i: int, state: dict[str, Any]) -> None:
        """Restore agent ``i`` from :meth:`agent_state` (every agent from the same step)."""
        if state["capacity"] != self.capacity or state["data"].shape[-1] != self.data.shape[-1]:
            raise ValueError("replay state of another buffer shape")
        self.data[i, : state["size"]] = state["data"]
        self.pos, self.size = state["pos"], state["size"]
