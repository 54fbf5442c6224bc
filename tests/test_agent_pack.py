"""A pack's worlds in one batched env: an agent trains the same alone and with any mates, and
what the trainer learns from is the env's reward."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import torch

import agent.train
from agent.config import resolve_config
from agent.envs import batched_env
from agent.train import train, train_many

BASE = {
    "env": {"max_steps": 30, "lidar": {"noise_std": 0.01}},
    "train": {"total_steps": 960, "num_envs": 4, "checkpoint_every": 480, "log_every": 240},
    "dqn": {"learning_starts": 240, "buffer_size": 2000, "batch_size": 16, "hidden": [16]},
    "eval": {"episodes": 8, "repeats": 1},
}


def _config(**overrides):
    return resolve_config(BASE, overrides)


def _run(out):
    log = pd.read_csv(out / "train_log.csv").drop(columns="wall_time")
    weights = torch.load(out / "policy.pt", weights_only=True)
    return (
        log,
        {k: v.numpy().tobytes() for k, v in weights.items()},
        (out / "episodes.csv").read_bytes(),
    )


@pytest.fixture(scope="module")
def alone(tmp_path_factory):
    out = tmp_path_factory.mktemp("alone")
    train(_config(seed=11), out)
    return _run(out)


@pytest.mark.parametrize("size", [2, 8])
def test_an_agent_trains_the_same_alone_and_in_a_pack_with_any_mates(alone, tmp_path, size):
    rng = np.random.default_rng(size)
    mates = [
        _config(
            seed=int(rng.integers(1000)),
            **{
                "reward.a1": float(rng.uniform(0, 0.5)),
                "reward.a3": float(rng.uniform(0, 0.5)),
                "reward.collision_penalty": -50.0,
            },
        )
        for _ in range(size - 1)
    ]
    if size > 2:  # a mate with another env config steps in an env of its own
        mates[0] = resolve_config(mates[0].model_dump(), {"env.lidar.noise_std": 0.0})
    position = size // 2
    configs = [*mates[:position], _config(seed=11), *mates[position:]]
    outs = [tmp_path / str(i) for i in range(size)]
    train_many(configs, outs)
    log, weights, episodes = _run(outs[position])
    pd.testing.assert_frame_equal(log, alone[0])
    assert weights == alone[1] and episodes == alone[2]
    assert _run(outs[position - 1])[1] != alone[1]


def test_the_trainer_learns_from_the_envs_reward(tmp_path, monkeypatch):
    returned, stored = [], []

    def recording_env(*args):
        env = batched_env(*args)
        step = env.step

        def recorded(actions):
            out = step(actions)
            returned.append(out[1].copy())
            return out

        env.step = recorded
        return env

    class RecordingBuffer(agent.train.ReplayBuffer):
        def add(self, obs, action, reward, next_obs, done):
            stored.append(reward.copy())
            super().add(obs, action, reward, next_obs, done)

    monkeypatch.setattr(agent.train, "ReplayBuffer", RecordingBuffer)
    configs = [_config(seed=1), _config(seed=2, **{"reward.a2": 3.0, "reward.a5": 0.2})]
    train_many(configs, [tmp_path / "a", tmp_path / "b"], make_env=recording_env)
    train_steps = len(stored)
    assert train_steps == 960 // 4
    scale = configs[0].dqn.reward_scale
    # training steps come first, then the evaluation's
    for env_reward, buffer_reward in zip(returned[:train_steps], stored, strict=True):
        expected = (env_reward * scale).astype(np.float32).reshape(2, 4)
        np.testing.assert_array_equal(buffer_reward, expected)
