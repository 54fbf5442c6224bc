"""Double DQN for a pack of agents: targets, Huber loss, Adam, per-agent gradient clipping,
Polyak/hard target updates and the epsilon-greedy schedule."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from agent.config import DQNConfig
from agent.network import PackedQNetwork


def linear_epsilon(step: int, start: float, end: float, duration: float) -> float:
    """Epsilon after ``step`` env steps: linear from ``start`` to ``end`` over ``duration``
    steps, then ``end``."""
    if duration <= 0:
        return end
    frac = min(step / duration, 1.0)
    return start + frac * (end - start)


def td_target(
    reward: torch.Tensor,
    done: torch.Tensor,
    gamma: float,
    next_q_online: torch.Tensor,
    next_q_target: torch.Tensor,
    double: bool = True,
) -> torch.Tensor:
    """One-step TD target ``r + gamma * (1 - done) * Q_target(s', a*)``.

    Double DQN (van Hasselt et al. 2016) picks ``a* = argmax_a Q_online(s', a)``; plain DQN picks
    ``argmax_a Q_target(s', a)``. Q tensors are ``(..., n_actions)``, the others ``(...)``.
    """
    chooser = next_q_online if double else next_q_target
    best = chooser.argmax(dim=-1, keepdim=True)
    next_value = next_q_target.gather(-1, best).squeeze(-1)
    return reward + gamma * (1.0 - done) * next_value


def epsilon_greedy(
    greedy: np.ndarray, epsilon: float, n_actions: int, rng: np.random.Generator
) -> np.ndarray:
    """Replace each greedy action by a uniform random one with probability ``epsilon``.

    Draws the same numbers whatever ``epsilon`` is, so the RNG stream advances identically.
    """
    explore = rng.random(greedy.shape) < epsilon
    random_actions = rng.integers(0, n_actions, greedy.shape)
    return np.where(explore, random_actions, greedy)


class Adam:
    """Adam (Kingma & Ba 2015) with torch.optim.Adam's defaults and arithmetic, written with plain
    elementwise tensor ops: each element's update depends on that element alone (packing-safe), and
    it avoids importing torch.optim, whose first use loads torch._dynamo (seconds per process)."""

    def __init__(
        self,
        params: Sequence[torch.Tensor],
        lr: float,
        betas: tuple[float, float] = (0.9, 0.999),
        eps: float = 1e-8,
    ) -> None:
        self.params = list(params)
        self.lr, self.betas, self.eps = lr, betas, eps
        self.step_count = 0
        self.exp_avg = [torch.zeros_like(p) for p in self.params]
        self.exp_avg_sq = [torch.zeros_like(p) for p in self.params]

    @torch.no_grad()
    def step(self, grads: Sequence[torch.Tensor]) -> None:
        """Apply one update from ``grads``, one per parameter."""
        b1, b2 = self.betas
        self.step_count += 1
        step_size = self.lr / (1 - b1**self.step_count)
        bias2_sqrt = (1 - b2**self.step_count) ** 0.5
        for p, g, m, v in zip(self.params, grads, self.exp_avg, self.exp_avg_sq, strict=True):
            m.mul_(b1).add_(g * (1 - b1))
            v.mul_(b2).add_(torch.mul(g, g).mul_(1 - b2))
            p.sub_(m.div(v.sqrt().div_(bias2_sqrt).add_(self.eps)).mul_(step_size))


class PackedDQN:
    """Online and target networks plus Adam for ``len(seeds)`` agents sharing one ``DQNConfig``.

    Each agent's gradient is its own loss's gradient (``grad``, one row per agent); clipping uses
    each agent's own gradient norm.
    """

    def __init__(self, obs_dim: int, n_actions: int, cfg: DQNConfig, seeds: Sequence[int]) -> None:
        self.cfg = cfg
        self.n_actions = n_actions
        self.online = PackedQNetwork(obs_dim, n_actions, cfg.hidden, seeds)
        self.target = PackedQNetwork(obs_dim, n_actions, cfg.hidden, seeds)
        self.target.load_state_dict(self.online.state_dict())
        self.grad = torch.zeros_like(self.online.flat)
        self.optimizer = Adam([self.online.flat], lr=cfg.lr)
        self.updates = 0

    @property
    def num_agents(self) -> int:
        return self.online.num_agents

    @torch.no_grad()
    def greedy_actions(self, obs: np.ndarray) -> np.ndarray:
        """Greedy actions ``(A, N)`` for observations ``(A, N, D)``."""
        return self.online(torch.from_numpy(obs)).argmax(dim=-1).numpy()

    @torch.no_grad()
    def update(self, batch: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """One gradient step per agent on its batch (arrays ``(A, B, ...)``); per agent ``(A,)``
        its TD loss and the mean Q of the batch's taken actions (before the step)."""
        cfg = self.cfg
        obs = torch.from_numpy(batch["obs"])
        next_obs = torch.from_numpy(batch["next_obs"])
        taken = torch.from_numpy(batch["action"]).long().unsqueeze(-1)
        next_q_target = self.target(next_obs)
        next_q_online = self.online(next_obs) if cfg.double else next_q_target
        target = td_target(
            torch.from_numpy(batch["reward"]),
            torch.from_numpy(batch["done"]),
            cfg.gamma,
            next_q_online,
            next_q_target,
            cfg.double,
        )
        activations = self.online.activations(obs)
        q_values = activations[-1][..., : self.n_actions]
        q = q_values.gather(-1, taken).squeeze(-1)
        losses = F.smooth_l1_loss(q, target, reduction="none").mean(dim=1)
        # d losses.sum() / d q: the Huber loss's derivative (beta 1), over the batch's mean
        grad_taken = (q - target).clamp(-1.0, 1.0) * (torch.ones(()) / q.shape[1])
        grad_q = torch.zeros_like(q_values).scatter_(-1, taken, grad_taken[..., None])
        self.online.backward(activations, grad_q, out=self.grad)
        self._clip_gradients()
        self.optimizer.step([self.grad])
        self.updates += 1
        if self.updates % cfg.target_every == 0:
            self._update_target()
        return losses.numpy(), q.mean(dim=1).numpy()

    @torch.no_grad()
    def _clip_gradients(self) -> None:
        norm = self.grad.square().sum(dim=1).sqrt()
        coef = (self.cfg.max_grad_norm / (norm + 1e-6)).clamp(max=1.0)
        self.grad.mul_(coef[:, None])

    @torch.no_grad()
    def _update_target(self) -> None:
        tau = self.cfg.tau
        for t, o in zip(self.target.parameters(), self.online.parameters()):
            if tau == 1.0:
                t.copy_(o)
            else:
                t.mul_(1.0 - tau).add_(o * tau)

    def agent_state(self, i: int) -> dict[str, Any]:
        """Agent ``i``'s networks and Adam moments (copies, for a checkpoint)."""
        opt = self.optimizer
        return {
            "online": self.online.agent_state_dict(i),
            "target": self.target.agent_state_dict(i),
            "adam_step": opt.step_count,
            "adam_exp_avg": [m[i].clone() for m in opt.exp_avg],
            "adam_exp_avg_sq": [v[i].clone() for v in opt.exp_avg_sq],
            "updates": self.updates,
        }

    @torch.no_grad()
    def load_agent_states(self, states: Sequence[dict[str, Any]]) -> None:
        """Restore every agent from :meth:`agent_state` (all taken at the same update)."""
        for i, s in enumerate(states):
            self.online.load_agent_state_dict(i, s["online"])
            self.target.load_agent_state_dict(i, s["target"])
            for k, (m, v) in enumerate(zip(self.optimizer.exp_avg, self.optimizer.exp_avg_sq)):
                m[i].copy_(s["adam_exp_avg"][k])
                v[i].copy_(s["adam_exp_avg_sq"][k])
        self.updates = states[0]["updates"]
        self.optimizer.step_count = states[0]["adam_step"]
