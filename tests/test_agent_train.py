"""Training: it learns, a packed agent equals the agent alone, and kill + resume is bit-identical.

The tests run on ``Corridor``, a tiny vector env with sim.BatchedNavEnv's contract (step/info,
SAME_STEP autoreset, get_state/set_state), so they are fast and independent of the simulator.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch

from agent.checkpoint import checkpoint_steps
from agent.config import resolve_config
from agent.train import train, train_many
from navdoe.errors import InputError
from sim.reward import total

GOAL, WALL, START = 0.9, 0.05, 0.2


class Corridor:
    """1-D corridor: x in [0, 1], actions move -0.1, 0, +0.1 plus noise; x < 0.05 collides,
    x >= 0.9 is the goal. Reward parts follow Eqs. 2-7 with the wall as the one obstacle. Like
    sim.BatchedNavEnv it holds one block of ``num_envs`` worlds per seed, each block with its own
    generator and reward config."""

    def __init__(self, scenario, num_envs, config, rewards, seeds):
        self.per_block = num_envs
        self.num_envs = num_envs * len(seeds)
        self.max_steps = config.max_steps
        self.random_start = config.random_start
        self.rngs = [np.random.default_rng(s) for s in seeds]
        self.weights = np.repeat([r.weights() for r in rewards], num_envs, axis=0)
        self.penalty = np.repeat([r.collision_penalty for r in rewards], num_envs)
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
        self.single_action_space = gym.spaces.Discrete(3)
        self.x = np.zeros(self.num_envs)
        self.t = np.zeros(self.num_envs, np.int64)
        self.path = np.zeros(self.num_envs)

    def _draw(self, draw, mask=None):
        """``draw(rng, k)`` of every block, for the worlds in ``mask`` (default: all)."""
        mask = np.ones(self.num_envs, bool) if mask is None else mask
        blocks = mask.reshape(len(self.rngs), self.per_block)
        return np.concatenate([draw(rng, int(m.sum())) for rng, m in zip(self.rngs, blocks)])

    def _start(self, mask):
        if self.random_start:
            self.x[mask] = self._draw(lambda rng, k: rng.uniform(0.1, 0.8, k), mask)
        else:
            self.x[mask] = START
        self.t[mask] = 0
        self.path[mask] = 0.0

    def _noise(self):
        return self._draw(lambda rng, k: rng.normal(0, 0.01, k))

    def _obs(self):
        return np.stack([self.x, GOAL - self.x, self._noise()], 1).astype(np.float32)

    def reset(self, seed=None):
        self._start(np.ones(self.num_envs, bool))
        return self._obs(), {}

    def step(self, actions):
        old = self.x.copy()
        self.x = np.clip(old + (np.asarray(actions) - 1) * 0.1 + self._noise(), 0, 1)
        self.t += 1
        self.path += np.abs(self.x - old)
        d_old, d_new = np.abs(GOAL - old), np.abs(GOAL - self.x)
        goal, collision = self.x >= GOAL, self.x < WALL
        parts = np.stack(
            [
                1 / np.maximum(d_new, 0.05) ** 2,
                np.where(goal, 100.0, (d_old - d_new) / np.maximum(d_old, d_new)),
                -1 / np.maximum(self.x, 0.01) ** 2,
                (self.x - old) / np.maximum(self.x, 0.01),
                -np.ones(self.num_envs),
            ],
            1,
        )
        terminated = goal | collision
        truncated = ~terminated & (self.t >= self.max_steps)
        ended = terminated | truncated
        final_obs = self._obs()
        info = {
            "reward_parts": parts,
            "collision": collision,
            "goal": goal,
            "final_obs": final_obs,
            "episode_steps": self.t.copy(),
            "episode_path_length": self.path.copy(),
        }
        self._start(ended)
        obs = np.where(ended[:, None], self._obs(), final_obs)
        reward = total(parts, collision, self.weights, self.penalty)
        return obs, reward, terminated, truncated, info

    def get_state(self, worlds=slice(None)):
        blocks = sorted({i // self.per_block for i in range(self.num_envs)[worlds]})
        return {
            "x": self.x[worlds].copy(),
            "t": self.t[worlds].copy(),
            "path": self.path[worlds].copy(),
            "rng": [self.rngs[b].bit_generator.state for b in blocks],
        }

    def set_state(self, state, worlds=slice(None)):
        self.x[worlds], self.t[worlds], self.path[worlds] = state["x"], state["t"], state["path"]
        blocks = sorted({i // self.per_block for i in range(self.num_envs)[worlds]})
        for b, rng_state in zip(blocks, state["rng"], strict=True):
            self.rngs[b].bit_generator.state = rng_state


def tiny_config(**overrides):
    base = {
        "env": {"max_steps": 40},
        "reward": {"a1": 0.01, "a2": 10, "a3": 0.01, "a4": 1, "a5": 1},
        "train": {"total_steps": 8000, "num_envs": 16, "checkpoint_every": 800, "log_every": 800},
        "dqn": {
            "learning_starts": 500,
            "buffer_size": 3000,
            "batch_size": 32,
            "hidden": [32, 32],
            "eps_fraction": 0.3,
        },
        "eval": {"episodes": 50, "repeats": 2},
    }
    return resolve_config(base, overrides)


def _weights(out: Path) -> dict[str, torch.Tensor]:
    return torch.load(out / "policy.pt", weights_only=True)


def _assert_same_run(a: Path, b: Path) -> None:
    wa, wb = _weights(a), _weights(b)
    assert wa.keys() == wb.keys()
    assert all(wa[k].numpy().tobytes() == wb[k].numpy().tobytes() for k in wa)
    for name in ("eval.csv", "episodes.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    la, lb = (pd.read_csv(d / "train_log.csv").drop(columns="wall_time") for d in (a, b))
    pd.testing.assert_frame_equal(la, lb)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("reference")
    train(tiny_config(), out, make_env=Corridor)
    return out


def test_training_learns_the_corridor_and_writes_its_files(reference):
    for name in (
        "train_log.csv",
        "learning_curve.png",
        "policy.pt",
        "config.yaml",
        "eval.csv",
        "episodes.csv",
    ):
        assert (reference / name).is_file(), name
    assert not (reference / "checkpoints").exists()
    log = pd.read_csv(reference / "train_log.csv")
    assert log.env_steps.tolist() == list(range(800, 8001, 800))
    assert log.episodes.is_monotonic_increasing
    np.testing.assert_allclose(
        log[["success_rate", "collision_rate", "timeout_rate"]].sum(axis=1), 100
    )
    assert log.a5_r5.eq(-1).all()  # a5 * r5 = 1 * -1 on every step
    ev = pd.read_csv(reference / "eval.csv")
    assert ev.success_rate.min() >= 80, (
        ev
    )  # random play from x = 0.2 reaches the goal far less often


def test_packed_agent_equals_agent_alone(reference, tmp_path):
    other = tiny_config(seed=7, **{"reward.a3": 0.5, "reward.a1": 0.3})
    third = tiny_config(seed=3, **{"reward.a2": 1})
    train_many(
        [other, tiny_config(), third],
        [tmp_path / "a", tmp_path / "b", tmp_path / "c"],
        make_env=Corridor,
    )
    _assert_same_run(reference, tmp_path / "b")
    assert _weights(tmp_path / "a")["net.0.weight"].ne(_weights(reference)["net.0.weight"]).any()


def test_pack_must_share_dqn_and_train_settings(tmp_path):
    with pytest.raises(InputError, match="dqn"):
        train_many(
            [tiny_config(), tiny_config(**{"dqn.lr": 0.01})],
            [tmp_path / "a", tmp_path / "b"],
            make_env=Corridor,
        )


_SCRIPT = """
import sys
sys.path.insert(0, {tests!r})
from test_agent_train import Corridor, tiny_config
from agent.train import train_many
configs = [tiny_config(**overrides) for overrides in {overrides!r}]
train_many(configs, {outs!r}, resume=True, make_env=Corridor)
"""


def _run_until(
    out: Path, condition, pack: dict[Path, dict] | None = None, timeout: float = 120
) -> int:
    """Run a resuming training of ``out`` (with ``tiny_config()``) in a subprocess, or of a ``pack``
    {out_dir: overrides}; SIGKILL it once ``condition()`` holds; return its exit status."""
    pack = pack or {out: {}}
    script = _SCRIPT.format(
        tests=str(Path(__file__).parent), overrides=list(pack.values()), outs=[str(d) for d in pack]
    )
    proc = subprocess.Popen([sys.executable, "-c", script])
    deadline = time.monotonic() + timeout
    while proc.poll() is None and time.monotonic() < deadline:
        if condition():
            proc.kill()
            break
        time.sleep(0.005)
    return proc.wait(timeout=timeout)


def test_kill_and_resume_is_bit_identical(reference, tmp_path):
    out = tmp_path / "run"

    def newest():
        return max(checkpoint_steps(out), default=0)

    assert _run_until(out, lambda: newest() >= 1600) == -9
    assert _run_until(out, lambda: newest() >= 4800) == -9
    assert 4800 <= newest() < 8000
    assert _run_until(out, lambda: (out / "policy.pt").is_file()) in (
        0,
        -9,
    )  # in evaluation, or done
    assert _run_until(out, lambda: False) == 0
    _assert_same_run(reference, out)


def test_a_killed_pack_resumes_alone_bit_identically(reference, tmp_path):
    out = tmp_path / "b"
    pack = {tmp_path / "a": {"seed": 7, "reward.a3": 0.5}, out: {}}
    assert _run_until(out, lambda: max(checkpoint_steps(out), default=0) >= 3200, pack) == -9
    assert _run_until(out, lambda: False) == 0  # agent b alone, from the pack's checkpoint
    _assert_same_run(reference, out)


def test_resume_of_a_finished_run_only_evaluates(reference, tmp_path):
    out = tmp_path / "run"
    train(tiny_config(), out, make_env=Corridor)
    log = (out / "train_log.csv").read_bytes()
    (out / "eval.csv").unlink()
    train(tiny_config(), out, resume=True, make_env=Corridor)
    assert (out / "train_log.csv").read_bytes() == log  # not retrained: same wall times
    _assert_same_run(reference, out)


def test_resume_with_another_config_is_refused(tmp_path):
    out = tmp_path / "run"
    assert _run_until(out, lambda: bool(checkpoint_steps(out))) == -9
    with pytest.raises(InputError, match="config"):
        train(tiny_config(**{"reward.a2": 2}), out, resume=True, make_env=Corridor)
