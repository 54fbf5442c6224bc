"""CartPole-v1 trained with navdoe's DQN (agent.dqn.PackedDQN, agent.replay.ReplayBuffer): the
``trainer:`` function of examples/cartpole_dqn/study.yaml, and the pattern to copy for a study
of your own training.

``train(config, out_dir, seed)`` gets the study's ``base:`` mapping with the factor levels set,
its own folder and its seed, and returns the responses: the greedy policy's mean return over
``eval.episodes`` episodes and the mean return of the last training episodes. Every random draw
comes from ``seed``; the trained network is saved in ``out_dir``, so a resumed job only
evaluates it again.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from agent.config import DQNConfig
from agent.dqn import PackedDQN, epsilon_greedy, linear_epsilon
from agent.replay import ReplayBuffer
from navdoe.atomic import write_with

ENV_ID = "CartPole-v1"
POLICY = "q_network.pt"


def train(config: dict[str, Any], out_dir: Path, seed: int) -> dict[str, float]:
    """Train a DQN agent on CartPole and evaluate its greedy policy."""
    torch.set_num_threads(1)  # one thread per job: the study's workers run side by side
    cfg = DQNConfig.model_validate(config.get("dqn", {}))
    budget, episodes = config["train"], config["eval"]["episodes"]
    seeds = np.random.SeedSequence(seed).generate_state(3)  # network, exploration, evaluation
    learner = PackedDQN(4, 2, cfg, [int(seeds[0])])
    train_return = float("nan")
    if (out_dir / POLICY).is_file():  # trained before the job was interrupted: evaluate again
        learner.online.load_state_dict(torch.load(out_dir / POLICY, weights_only=True))
    else:
        train_return = _learn(learner, cfg, budget["total_steps"], budget["num_envs"],
                              np.random.default_rng(seeds[1]))
        state = learner.online.state_dict()
        write_with(out_dir / POLICY, lambda path: torch.save(state, path))
        write_with(out_dir / "train_return.txt", lambda p: p.write_text(f"{train_return!r}\n"))
    train_return = float((out_dir / "train_return.txt").read_text())
    return {"mean_return": _evaluate(learner, episodes, int(seeds[2])),
            "train_return": train_return}


def _learn(learner: PackedDQN, cfg: DQNConfig, total_steps: int, num_envs: int,
           rng: np.random.Generator) -> float:
    """Train for ``total_steps`` env steps on ``num_envs`` CartPoles; the mean return of the last
    20 finished training episodes."""
    envs = gym.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode="sync")
    obs, _ = envs.reset(seed=int(rng.integers(2**31)))
    replay = ReplayBuffer(1, cfg.buffer_size, 4)
    returns, finished = np.zeros(num_envs), []
    resetting = np.zeros(num_envs, bool)  # gymnasium's next-step autoreset: this step resets
    for step in range(0, total_steps, num_envs):
        epsilon = linear_epsilon(step, cfg.eps_start, cfg.eps_end, cfg.eps_fraction * total_steps)
        greedy = learner.greedy_actions(obs[None].astype(np.float32))[0]
        action = epsilon_greedy(greedy, epsilon, 2, rng)
        next_obs, reward, terminated, truncated, _ = envs.step(action)
        keep = ~resetting
        replay.add(obs[keep][None], action[keep][None], cfg.reward_scale * reward[keep][None],
                   next_obs[keep][None], terminated[keep][None].astype(np.float32))
        returns += np.where(keep, reward, 0.0)
        done = (terminated | truncated) & keep
        finished += returns[done].tolist()
        returns[done] = 0.0
        resetting, obs = done, next_obs
        if replay.size >= max(cfg.learning_starts, cfg.batch_size) and \
                (step // num_envs) % max(1, cfg.train_every // num_envs) == 0:
            learner.update(replay.sample([rng], cfg.batch_size))
    envs.close()
    return float(np.mean(finished[-20:])) if finished else 0.0


def _evaluate(learner: PackedDQN, episodes: int, seed: int) -> float:
    """Mean return of ``episodes`` greedy episodes (one per env, seeds from ``seed``)."""
    envs = gym.make_vec(ENV_ID, num_envs=episodes, vectorization_mode="sync")
    obs, _ = envs.reset(seed=seed)
    returns, running = np.zeros(episodes), np.ones(episodes, bool)
    while running.any():
        action = learner.greedy_actions(obs[None].astype(np.float32))[0]
        obs, reward, terminated, truncated, _ = envs.step(action)
        returns += np.where(running, reward, 0.0)
        running &= ~(terminated | truncated)
    envs.close()
    return float(returns.mean())
