"""The training log of one agent: rolling episode outcomes, weighted reward parts, loss; its CSV
and its learning-curve picture."""

from __future__ import annotations

import math
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from navdoe.atomic import write_with

PART_COLUMNS = ("a1_r1", "a2_r2", "a3_r3", "a4_r4", "a5_r5", "collision_penalty")
COLUMNS = (
    "env_steps",
    "episodes",
    "success_rate",
    "collision_rate",
    "timeout_rate",
    "mean_return",
    "mean_length",
    *PART_COLUMNS,
    "loss",
    "mean_q",
    "epsilon",
    "wall_time",
)


class TrainingLog:
    """Statistics of one agent's training, summarised into a row every ``log_every`` env steps.

    Rates (%), ``mean_return`` (unscaled, undiscounted) and ``mean_length`` (steps) are over the
    last ``window`` ended episodes; the weighted reward parts are per-step means, ``loss`` the
    mean TD loss and ``mean_q`` the mean Q of the updates' taken actions (scaled reward), over
    the steps since the previous row.
    """

    def __init__(self, num_envs: int, window: int) -> None:
        self.episode_return = np.zeros(num_envs)
        self.episode_length = np.zeros(num_envs, dtype=np.int64)
        self.outcomes: deque[int] = deque(maxlen=window)
        self.returns: deque[float] = deque(maxlen=window)
        self.lengths: deque[int] = deque(maxlen=window)
        self.episodes = 0
        self.part_sums = np.zeros(len(PART_COLUMNS))
        self.steps = 0
        self.loss_sum = 0.0
        self.q_sum = 0.0
        self.updates = 0
        self.rows: list[dict[str, float]] = []

    def record_step(
        self, weighted_parts: np.ndarray, reward: np.ndarray, ended: np.ndarray, outcome: np.ndarray
    ) -> None:
        """Add one vector step: weighted parts ``(N, 6)``, reward, ended mask, outcome codes."""
        self.part_sums += weighted_parts.sum(axis=0)
        self.steps += len(reward)
        self.episode_return += reward
        self.episode_length += 1
        if ended.any():
            self.outcomes.extend(outcome[ended].tolist())
            self.returns.extend(self.episode_return[ended].tolist())
            self.lengths.extend(self.episode_length[ended].tolist())
            self.episodes += int(ended.sum())
            self.episode_return[ended] = 0.0
            self.episode_length[ended] = 0

    def record_update(self, loss: float, mean_q: float) -> None:
        """Add one gradient step's TD loss and mean Q."""
        self.loss_sum += loss
        self.q_sum += mean_q
        self.updates += 1

    def add_row(self, env_steps: int, epsilon: float, wall_time: float) -> dict[str, float]:
        """Close the interval: append and return its row."""
        outcomes = np.asarray(self.outcomes, dtype=np.int64)
        rates = (
            (100.0 * np.bincount(outcomes, minlength=3) / len(outcomes))
            if len(outcomes)
            else [np.nan] * 3
        )
        parts = self.part_sums / self.steps if self.steps else np.full(len(PART_COLUMNS), np.nan)
        row = {
            "env_steps": env_steps,
            "episodes": self.episodes,
            "success_rate": rates[0],
            "collision_rate": rates[1],
            "timeout_rate": rates[2],
            "mean_return": float(np.mean(self.returns)) if self.returns else np.nan,
            "mean_length": float(np.mean(self.lengths)) if self.lengths else np.nan,
            **dict(zip(PART_COLUMNS, parts.tolist())),
            "loss": self.loss_sum / self.updates if self.updates else np.nan,
            "mean_q": self.q_sum / self.updates if self.updates else np.nan,
            "epsilon": epsilon,
            "wall_time": wall_time,
        }
        self.rows.append(row)
        self.part_sums[:] = 0.0
        self.steps = 0
        self.loss_sum = 0.0
        self.q_sum = 0.0
        self.updates = 0
        return row

    def frame(self) -> pd.DataFrame:
        return pd.DataFrame(self.rows, columns=list(COLUMNS))

    def state(self) -> dict[str, Any]:
        return {
            "episode_return": self.episode_return.copy(),
            "episode_length": self.episode_length.copy(),
            "outcomes": list(self.outcomes),
            "returns": list(self.returns),
            "lengths": list(self.lengths),
            "episodes": self.episodes,
            "part_sums": self.part_sums.copy(),
            "steps": self.steps,
            "loss_sum": self.loss_sum,
            "q_sum": self.q_sum,
            "updates": self.updates,
            "rows": [dict(r) for r in self.rows],
        }

    def load_state(self, state: dict[str, Any]) -> None:
        self.episode_return = state["episode_return"].copy()
        self.episode_length = state["episode_length"].copy()
        self.outcomes = deque(state["outcomes"], maxlen=self.outcomes.maxlen)
        self.returns = deque(state["returns"], maxlen=self.returns.maxlen)
        self.lengths = deque(state["lengths"], maxlen=self.lengths.maxlen)
        self.episodes = state["episodes"]
        self.part_sums = state["part_sums"].copy()
        self.steps, self.loss_sum, self.q_sum, self.updates = (
            state["steps"],
            state["loss_sum"],
            state["q_sum"],
            state["updates"],
        )
        self.rows = [dict(r) for r in state["rows"]]


def learning_speed(log: pd.DataFrame, threshold: float) -> tuple[float, float]:
    """How fast an agent learned, from its training log: the area under its rolling training
    success curve as a share of the budget (%: each row's rate held over the steps since the
    previous row, a rate before the first ended episode counted 0), and the env steps at which
    the rate first reached ``threshold`` % (the budget, the log's last step, if never: censored
    there)."""
    steps = log["env_steps"].to_numpy(float)
    rate = np.nan_to_num(log["success_rate"].to_numpy(float), nan=0.0)
    if not len(steps):
        return math.nan, math.nan
    area = float(np.sum(rate * np.diff(steps, prepend=0.0)) / steps[-1])
    reached = np.flatnonzero(rate >= threshold)
    return area, float(steps[reached[0]] if len(reached) else steps[-1])


def write_log(log: pd.DataFrame, path: str | Path) -> None:
    """Write the log CSV atomically."""
    write_with(path, lambda p: log.to_csv(p, index=False))


def plot_learning_curve(log: pd.DataFrame, path: str | Path, title: str = "") -> None:
    """Draw outcome rates, mean return, weighted reward parts and loss/epsilon against env steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = log["env_steps"]
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    ax = axes[0, 0]
    for col, color in (
        ("success_rate", "tab:green"),
        ("collision_rate", "tab:red"),
        ("timeout_rate", "tab:gray"),
    ):
        ax.plot(x, log[col], label=col.removesuffix("_rate"), color=color)
    ax.set_ylabel("rolling rate (%)")
    ax.set_ylim(-2, 102)
    ax.legend(loc="best", fontsize=8)
    axes[0, 1].plot(x, log["mean_return"], color="tab:blue")
    axes[0, 1].set_ylabel("rolling mean return")
    for col in PART_COLUMNS:
        axes[1, 0].plot(x, log[col], label=col)
    axes[1, 0].set_ylabel("weighted reward per step")
    axes[1, 0].legend(loc="best", fontsize=8)
    ax = axes[1, 1]
    ax.plot(x, log["loss"], color="tab:purple")
    ax.set_ylabel("TD loss (Huber)")
    eps = ax.twinx()
    eps.plot(x, log["epsilon"], color="tab:orange", linestyle="--")
    eps.set_ylabel("epsilon", color="tab:orange")
    for ax in axes[1]:
        ax.set_xlabel("env steps")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.subplots_adjust(left=0.07, right=0.93, bottom=0.08, top=0.93, wspace=0.25, hspace=0.08)
    write_with(path, lambda p: fig.savefig(p, format="png", dpi=100))
    plt.close(fig)
