"""Speed of the DQN agent, beside Stable-Baselines3's DQN with the same hyperparameters.

    .venv/bin/python bench/bench_agent.py                 # default budget (TrainBudget: 300k steps)
    .venv/bin/python bench/bench_agent.py --steps 50000   # shorter
    .venv/bin/python bench/bench_agent.py --no-sb3 --no-baseline --set dqn.double=false  # a variant

Prints:
1. agent updates per second (batch 256, MLP 64-64) for one agent and packs of 8 and 32, with the
   speed-up per agent over one agent alone; beside it the baseline, the same update with its
   gradient from torch autograd (``AutogradDQN``, how updates ran before), which must give the
   same bits: the speed-up of the gradient by hand; and the same update with the head stored
   with its 10 columns (``NarrowHeadDQN``, before commit 41bd087): the speed-up of the padded head;
2. env steps per second of training collection (action selection, env step, replay; no updates);
3. one training at the budget (reward weights of the issue's best prototype setting), its wall
   time and steps/s, and one 3 x 1000 evaluation on `test`, its wall time and success rate;
4. a pack of 8 agents (8 seeds) trained together for the same steps, their worlds in one batched
   env: wall time per agent and success over the 8 seeds; beside it the baseline, the same pack
   with every agent's worlds stepped as an env of their own (``PerAgentEnvs``, how packs stepped
   before), whose results must be bit-identical: the throughput ratio per agent;
5. SB3 DQN on ``sim.NavEnv`` (DummyVecEnv of num_envs worlds, same lr, buffer, batch, gamma,
   exploration, learning starts, gradient steps per transition, grad clipping, Huber loss, net;
   Polyak tau matched per env step, reward scaled the same) for the same steps and
   ``--sb3-seeds`` seeds, evaluated with the same protocol; and the throughput ratio ours / SB3.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

import sim
from agent.config import DQNConfig, TrainConfig, parse_set_options, resolve_config
from agent.dqn import Adam, PackedDQN, td_target
from agent.envs import batched_env
from agent.evaluate import evaluate, greedy_policy
from agent.network import PackedQNetwork, QNetwork
from agent.policy import POLICY_FILE
from agent.replay import ReplayBuffer
from agent.train import train, train_many

BEST = {"reward.a1": 0.5, "reward.a2": 20, "reward.a3": 0.01, "reward.a4": 2, "reward.a5": 0.1}


class PerAgentEnvs:
    """The baseline stepping of a pack: one ``sim.BatchedNavEnv`` per agent (block), stepped one
    after another, behind the ``agent.envs.EnvFactory`` contract."""

    def __init__(self, scenario, num_envs, config, rewards, seeds) -> None:
        self.envs = [
            sim.BatchedNavEnv(scenario, num_envs, config, r, s) for r, s in zip(rewards, seeds)
        ]
        self.per_block = num_envs
        self.num_envs = num_envs * len(self.envs)
        self.single_observation_space = self.envs[0].single_observation_space
        self.single_action_space = self.envs[0].single_action_space

    def reset(self) -> tuple[np.ndarray, dict]:
        return np.concatenate([e.reset()[0] for e in self.envs]), {}

    def step(self, actions: np.ndarray) -> tuple:
        results = [e.step(a) for e, a in zip(self.envs, np.split(actions, len(self.envs)))]
        obs, reward, terminated, truncated = (
            np.concatenate(x) for x in zip(*(r[:4] for r in results))
        )
        info = {k: np.concatenate([r[4][k] for r in results]) for k in results[0][4]}
        return obs, reward, terminated, truncated, info

    def _env(self, worlds: slice) -> sim.BatchedNavEnv:
        return self.envs[worlds.start // self.per_block]

    def get_state(self, worlds: slice) -> dict:
        return self._env(worlds).get_state()

    def set_state(self, state: dict, worlds: slice) -> None:
        self._env(worlds).set_state(state)


class AutogradDQN(PackedDQN):
    """The baseline update: the loss's gradient from torch autograd (``backward`` through views
    of ``flat``), as ``PackedDQN.update`` computed it before its gradient was taken by hand."""

    def update(self, batch: dict[str, np.ndarray]) -> np.ndarray:
        cfg, flat = self.cfg, self.online.flat
        obs, next_obs = torch.from_numpy(batch["obs"]), torch.from_numpy(batch["next_obs"])
        taken = torch.from_numpy(batch["action"]).long().unsqueeze(-1)
        with torch.no_grad():
            target = td_target(
                torch.from_numpy(batch["reward"]),
                torch.from_numpy(batch["done"]),
                cfg.gamma,
                self.online(next_obs),
                self.target(next_obs),
            )
        flat.requires_grad_(True)
        x, layers = obs, self.online.layers()  # views made now: they carry gradients
        for k, (w, b) in enumerate(layers):
            x = torch.baddbmm(b, x, w)
            x = torch.relu(x) if k < len(layers) - 1 else x
        q = x.gather(-1, taken).squeeze(-1)
        losses = F.smooth_l1_loss(q, target, reduction="none").mean(dim=1)
        flat.grad = None
        losses.sum().backward()
        flat.requires_grad_(False)
        assert flat.grad is not None  # every parameter enters the loss
        self.grad.copy_(flat.grad)
        self._clip_gradients()
        self.optimizer.step([self.grad])
        self.updates += 1
        if self.updates % cfg.target_every == 0:
            self._update_target()
        return losses.detach().numpy()


class NarrowHeadDQN(PackedDQN):
    """The baseline network layout: the head stored with its ``n_actions`` columns alone, as
    before commit 41bd087 (2026-12-17; MKL's batched products with 10 columns are slow on some
    machines)."""

    def __init__(self, obs_dim: int, n_actions: int, cfg: DQNConfig, seeds: list[int]) -> None:
        super().__init__(obs_dim, n_actions, cfg, seeds)
        self.online = PackedQNetwork(obs_dim, n_actions, cfg.hidden, seeds, head_columns=1)
        self.target = PackedQNetwork(obs_dim, n_actions, cfg.hidden, seeds, head_columns=1)
        self.target.load_state_dict(self.online.state_dict())
        self.grad = torch.zeros_like(self.online.flat)
        self.optimizer = Adam([self.online.flat], lr=cfg.lr)


def bench_updates(
    cfg: DQNConfig, obs_dim: int, n_actions: int
) -> dict[int, tuple[float, float, float]]:
    """Seconds per update (sampling included) of packs of 1, 8 and 32 agents: by hand, the
    autograd baseline and the unpadded head's baseline, timed in turns; checks that the first
    two reach the same weights."""
    if not cfg.double:
        raise SystemExit("the update benchmark's autograd baseline is Double DQN's")
    out = {}
    g = np.random.default_rng(0)
    for agents in (1, 8, 32):
        buf = ReplayBuffer(agents, 20_000, obs_dim)
        for _ in range(20):
            n = 1000
            buf.add(
                g.random((agents, n, obs_dim), np.float32),
                g.integers(0, n_actions, (agents, n)),
                g.random((agents, n), np.float32),
                g.random((agents, n, obs_dim), np.float32),
                np.zeros((agents, n), np.float32),
            )
        learners = [
            cls(obs_dim, n_actions, cfg, list(range(agents)))
            for cls in (PackedDQN, AutogradDQN, NarrowHeadDQN)
        ]
        times = [0.0, 0.0, 0.0]
        n = max(30, 600 // agents)
        for turn in range(6):
            for k, learner in enumerate(learners):
                rngs = [np.random.default_rng(turn * agents + i) for i in range(agents)]
                start = time.perf_counter()
                for _ in range(n if turn else 10):
                    learner.update(buf.sample(rngs, cfg.batch_size))
                times[k] += (time.perf_counter() - start) * (turn > 0)
        if not learners[0].online.flat.equal(learners[1].online.flat):
            raise SystemExit("the update by hand and the autograd baseline reached other weights")
        out[agents] = (times[0] / (5 * n), times[1] / (5 * n), times[2] / (5 * n))
    return out


def bench_collection(config: TrainConfig, steps: int) -> float:
    """Env steps per second of collection alone (learning never starts)."""
    cfg = resolve_config(
        config.model_dump(),
        {
            "train.total_steps": steps,
            "dqn.learning_starts": steps,
            "eval.episodes": 1,
            "eval.repeats": 1,
        },
    )
    with tempfile.TemporaryDirectory() as tmp:
        result = train(cfg, tmp)
    return steps / float(result.log.wall_time.iloc[-1])


def train_pack(config: TrainConfig, seeds: range, make_env=batched_env) -> tuple[float, list]:
    """Train ``config`` with every seed in one pack; (training wall seconds, results)."""
    configs = [resolve_config(config.model_dump(), {"seed": s}) for s in seeds]
    with tempfile.TemporaryDirectory() as tmp:
        results = train_many(configs, [Path(tmp) / str(s) for s in seeds], make_env=make_env)
        weights = [torch.load(r.policy_path, weights_only=True) for r in results]
    return float(results[0].log.wall_time.iloc[-1]), list(zip(results, weights))


def sb3_train_and_evaluate(config: TrainConfig, steps: int) -> tuple[float, float]:
    """Train SB3's DQN with ``config``'s hyperparameters; return (wall seconds, mean success %)."""
    import gymnasium as gym
    from stable_baselines3 import DQN
    from stable_baselines3.common.env_util import make_vec_env

    import sim

    d, b = config.dqn, config.train

    def make() -> gym.Env:
        env = sim.NavEnv(config.scenario.train, config.env, config.reward)
        return gym.wrappers.TransformReward(env, lambda r: r * d.reward_scale)

    venv = make_vec_env(make, n_envs=b.num_envs, seed=config.seed)
    updates_per_vec_step = b.num_envs // d.train_every
    model = DQN(
        "MlpPolicy",
        venv,
        learning_rate=d.lr,
        buffer_size=d.buffer_size,
        learning_starts=d.learning_starts,
        batch_size=d.batch_size,
        gamma=d.gamma,
        train_freq=1,
        gradient_steps=updates_per_vec_step,
        tau=1 - (1 - d.tau) ** updates_per_vec_step,
        target_update_interval=1,
        exploration_fraction=d.eps_fraction,
        exploration_initial_eps=d.eps_start,
        exploration_final_eps=d.eps_end,
        max_grad_norm=d.max_grad_norm,
        policy_kwargs={"net_arch": list(d.hidden)},
        seed=config.seed,
        device="cpu",
        verbose=0,
    )
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    wall = time.perf_counter() - start
    result = evaluate(lambda obs, env: model.predict(obs, deterministic=True)[0], config)
    return wall, float(result.repeats.success_rate.mean())


def alone(config: TrainConfig, steps: int) -> tuple[float, float, Any]:
    """Sections 1-3: updates, collection, one training and its evaluation; returns (training
    wall seconds, env steps/s, evaluation)."""
    obs_dim, n_actions = config.env.lidar.n_beams + 3, len(config.env.action_table())
    print(
        "1. agent updates (sampling included), batch",
        config.dqn.batch_size,
        "MLP",
        config.dqn.hidden,
    )
    per_update = bench_updates(config.dqn, obs_dim, n_actions)
    for agents, (sec, autograd, narrow) in per_update.items():
        print(
            f"   pack of {agents:2d}: {sec * 1e3:7.2f} ms/update  "
            f"{agents / sec:8.0f} agent-updates/s  "
            f"x{per_update[1][0] * agents / sec:.2f} per agent vs alone; "
            f"autograd baseline {autograd * 1e3:.2f} ms: x{autograd / sec:.2f}, same weights; "
            f"unpadded head {narrow * 1e3:.2f} ms: x{narrow / sec:.2f}"
        )

    collect = bench_collection(config, min(steps, 50_000))
    print(f"2. collection ({config.train.num_envs} worlds, no updates): {collect:,.0f} env steps/s")

    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        result = train(config, tmp)
        wall = time.perf_counter() - start
        net = QNetwork.from_state_dict(torch.load(Path(tmp) / POLICY_FILE, weights_only=True))
        start = time.perf_counter()
        ev = evaluate(greedy_policy(net), config)
        eval_wall = time.perf_counter() - start
    train_wall = float(result.log.wall_time.iloc[-1])
    print(
        f"3. one training, {steps:,} steps: {train_wall:.1f} s training "
        f"({steps / train_wall:,.0f} env steps/s), {wall:.1f} s with writing and evaluation"
    )
    print(
        f"   evaluation {config.eval.repeats} x {config.eval.episodes} on {config.scenario.eval}: "
        f"{eval_wall:.1f} s; {ev.summary()}"
    )
    return train_wall, steps / train_wall, ev


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=TrainConfig().train.total_steps)
    parser.add_argument(
        "--no-sb3", action="store_true", help="skip the Stable-Baselines3 comparison"
    )
    parser.add_argument("--no-pack", action="store_true", help="skip the pack-of-8 training")
    parser.add_argument(
        "--no-baseline", action="store_true", help="skip the pack-of-8 baseline (per-agent envs)"
    )
    parser.add_argument(
        "--pack-only", action="store_true", help="skip sections 1-3 (updates, collection, alone)"
    )
    parser.add_argument(
        "--pack-sizes",
        type=int,
        nargs="+",
        help="only train packs of these sizes, in this order "
        "(seeds 0..n-1), and print each one's seconds per agent",
    )
    parser.add_argument("--sb3-seeds", type=int, default=3, help="SB3 trainings")
    parser.add_argument("--sb3-first", type=int, default=0, help="seed of the first SB3 training")
    parser.add_argument(
        "--set", nargs="*", default=[], help="config overrides key=value (e.g. dqn.double=false)"
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    overrides = {**BEST, **parse_set_options(args.set), "train.total_steps": args.steps}
    config = resolve_config({}, overrides)
    print(f"config overrides: {overrides}")
    if args.pack_sizes:
        for size in args.pack_sizes:
            wall, _ = train_pack(config, range(size))
            print(
                f"pack of {size}, {args.steps:,} steps each: {wall:.1f} s training = "
                f"{wall / size:.2f} s per agent",
                flush=True,
            )
        return
    train_wall = ours_sps = ev = None
    if not args.pack_only:
        train_wall, ours_sps, ev = alone(config, args.steps)

    pack_wall = None
    if not args.no_pack:
        pack_wall, packed = train_pack(config, range(8))
        rates = [r.evaluation.repeats.success_rate.mean() for r, _ in packed]
        print(
            f"4. pack of 8 agents, {args.steps:,} steps each, one batched env: {pack_wall:.1f} s "
            f"training = {pack_wall / 8:.1f} s per agent"
            + ("" if train_wall is None else f" (x{train_wall * 8 / pack_wall:.2f} vs alone)")
            + f"; success {np.mean(rates):.1f} +- {np.std(rates, ddof=1):.1f}% over 8 seeds "
            f"({', '.join(f'{r:.1f}' for r in rates)})",
            flush=True,
        )
        if not args.no_baseline:
            base_wall, baseline = train_pack(config, range(8), make_env=PerAgentEnvs)
            same = all(
                all(w1[k].equal(w2[k]) for k in w1) for (_, w1), (_, w2) in zip(packed, baseline)
            )
            print(
                f"   baseline, the same pack with one env per agent: {base_wall:.1f} s training = "
                f"{base_wall / 8:.1f} s per agent; throughput per agent one env / per-agent envs: "
                f"x{base_wall / pack_wall:.2f}; bit-identical policies: {same}"
            )

    if not args.no_sb3:
        runs = []
        for seed in range(args.sb3_first, args.sb3_first + args.sb3_seeds):
            cfg = resolve_config(config.model_dump(), {"seed": seed})
            runs.append(sb3_train_and_evaluate(cfg, args.steps))
            wall, rate = runs[-1]
            print(f"   SB3 seed {seed}: {wall:.1f} s, success {rate:.1f}%", flush=True)
        sb3_wall = float(np.mean([w for w, _ in runs]))
        sb3_rates = [r for _, r in runs]
        sb3_sps = args.steps / sb3_wall
        spread = f" +- {np.std(sb3_rates, ddof=1):.1f}" if len(runs) > 1 else ""
        print(
            f"5. SB3 DQN, {args.steps:,} steps, {len(runs)} seeds: {sb3_wall:.1f} s each "
            f"({sb3_sps:,.0f} env steps/s); success {np.mean(sb3_rates):.1f}{spread}%"
        )
        ours = [] if ours_sps is None else [f"x{ours_sps / sb3_sps:.2f} alone"]
        if pack_wall is not None:
            ours.append(f"x{args.steps * 8 / pack_wall / sb3_sps:.2f} per agent in a pack of 8")
        print(f"   throughput ours / SB3: {', '.join(ours)}")


if __name__ == "__main__":
    main()
