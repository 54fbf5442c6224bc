"""The evaluation protocol (docs/files.md): ``repeats`` independent repeats of ``episodes``.

Each repeat steps ``episodes`` worlds of the evaluation scenario as one batch, from the
scenario's start pose, with its own seed derived from the run's seed; the first episode of every
world counts. An episode is a success (goal reached), a collision, or a timeout (step limit).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch

from agent.config import TrainConfig
from agent.envs import EnvFactory, batched_env
from agent.network import QNetwork
from agent.seeding import Stream, derive_seed
from navdoe.atomic import write_with
from sim.outcome import OUTCOMES, outcome_codes

Policy = Callable[[np.ndarray, Any], np.ndarray]
"""``(obs (N, D), env) -> actions (N,)``; the env is there for privileged planners."""

ProgressFn = Callable[[str, int, int], None]
"""``(phase, done, total)``: called as long work advances (phase ``"train"`` or ``"evaluate"``)."""

def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval (Wilson 1927) of a binomial proportion, as fractions in [0, 1]."""
    from statsmodels.stats.proportion import proportion_confint  # the stats stack, only when used

    if n == 0:
        return 0.0, 1.0
    low, high = proportion_confint(successes, n, alpha=1 - confidence, method="wilson")
    # at 0 or n successes a bound is exactly 0 or 1 (the formula leaves rounding error there)
    return (0.0 if successes == 0 else float(low)), (1.0 if successes == n else float(high))


def greedy_policy(net: QNetwork) -> Policy:
    """The policy that takes ``argmax_a Q(obs, a)``."""

    @torch.no_grad()
    def act(obs: np.ndarray, env: Any) -> np.ndarray:
        return net(torch.from_numpy(obs)).argmax(dim=-1).numpy()

    return act


@dataclass
class EvalResult:
    """Per-repeat counts (``repeats``: eval.csv) and per-episode records (``episodes``)."""

    repeats: pd.DataFrame
    episodes: pd.DataFrame

    def write(self, out_dir: str | Path) -> None:
        """Write ``eval.csv`` and ``episodes.csv`` into ``out_dir`` atomically."""
        out_dir = Path(out_dir)
        write_with(out_dir / "eval.csv", lambda p: self.repeats.to_csv(p, index=False))
        write_with(out_dir / "episodes.csv", lambda p: self.episodes.to_csv(p, index=False))

    def summary(self) -> str:
        """One line: success rate of every repeat with its Wilson 95% interval, and the mean."""
        parts = [
            f"{r.success_rate:.1f}% [{r.wilson_low:.1f}, {r.wilson_high:.1f}]"
            for r in self.repeats.itertuples()
        ]
        return f"success {', '.join(parts)}; mean {self.repeats.success_rate.mean():.1f}%"


def run_episodes(policy: Policy, env: Any, num_envs: int, max_steps: int) -> dict[str, np.ndarray]:
    """Step ``env`` until each of its ``num_envs`` worlds has ended its first episode.

    Returns per world ``outcome`` (index into OUTCOMES), ``steps`` and ``path_length``.
    """
    obs, _ = env.reset()
    finished = np.zeros(num_envs, bool)
    outcome = np.zeros(num_envs, np.int64)
    steps = np.zeros(num_envs, np.int64)
    path = np.zeros(num_envs, np.float64)
    for _ in range(max_steps + 1):
        obs, _, terminated, truncated, info = env.step(policy(obs, env))
        ended = (terminated | truncated) & ~finished
        if ended.any():
            outcome[ended] = outcome_codes(info["goal"][ended], info["collision"][ended])
            steps[ended] = info["episode_steps"][ended]
            path[ended] = info["episode_path_length"][ended]
            finished |= ended
        if finished.all():
            return {"outcome": outcome, "steps": steps, "path_length": path}
    raise RuntimeError(f"{(~finished).sum()} worlds did not end within max_steps={max_steps}")


def evaluate(
    policy: Policy,
    config: TrainConfig,
    scenario: str | None = None,
    make_env: EnvFactory = batched_env,
    progress: ProgressFn | None = None,
) -> EvalResult:
    """Run the protocol of ``config.eval`` with ``policy`` on ``scenario`` (default: the
    config's evaluation scenario)."""
    torch.set_num_threads(1)
    scenario = scenario or config.scenario.eval
    n, repeats = config.eval.episodes, config.eval.repeats
    env_config = config.env.model_copy(update={"random_start": False})
    rows, episodes = [], []
    for r in range(repeats):
        seed = derive_seed(config.seed, Stream.EVAL_ENV, r)
        env = make_env(scenario, n, env_config, [config.reward], [seed])
        res = run_episodes(policy, env, n, config.env.max_steps)
        counts = np.bincount(res["outcome"], minlength=3)
        low, high = wilson_interval(int(counts[0]), n)
        rows.append(
            {
                "repeat": r,
                "episodes": n,
                "successes": int(counts[0]),
                "collisions": int(counts[1]),
                "timeouts": int(counts[2]),
                "success_rate": 100.0 * counts[0] / n,
                "wilson_low": 100.0 * low,
                "wilson_high": 100.0 * high,
            }
        )
        episodes.append(
            pd.DataFrame(
                {
                    "repeat": r,
                    "episode": np.arange(n),
                    "outcome": np.asarray(OUTCOMES)[res["outcome"]],
                    "steps": res["steps"],
                    "path_length": res["path_length"],
                }
            )
        )
        if progress:
            progress("evaluate", r + 1, repeats)
    return EvalResult(pd.DataFrame(rows), pd.concat(episodes, ignore_index=True))
