"""What TensorBoard logging costs a training: one agent of the default study's config trained
with and without its TensorBoard scalars (``agent.train.train(..., tensorboard=DIR)``), turn
about, at the default log interval and at a ten times denser one.

    .venv/bin/python bench/bench_tensorboard.py                 # 40,000 steps, 3 turns
    .venv/bin/python bench/bench_tensorboard.py --steps 20000 --turns 2

Prints the training seconds (train_log.csv's last wall_time: the training loop alone, without the
evaluation) of each, their ratio (with / without; the baseline is the same training without
TensorBoard, in the same turn), and checks that both runs trained the same agent. The trainings
are too short for their ratio to resolve a cost this small from the machine's noise, so it also
times the writing itself: one row of scalars, against the training time between two rows.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from agent.config import resolve_config
from agent.tensorboard import ScalarLog
from agent.train import train
from agent.training_log import COLUMNS


def run(steps: int, log_every: int, out: Path, tensorboard: Path | None) -> float:
    config = resolve_config({"train": {"total_steps": steps, "log_every": log_every},
                             "eval": {"episodes": 10, "repeats": 1}}, {"seed": 1})
    train(config, out, tensorboard=tensorboard)
    return float(pd.read_csv(out / "train_log.csv").wall_time.iloc[-1])


def row_seconds(root: Path, rows: int = 1000) -> float:
    """Seconds one ``ScalarLog.add_row`` takes (its 16 scalars and the flush), over ``rows``."""
    log = ScalarLog(root / "rows", 0)
    row = {column: 1.0 for column in COLUMNS}
    start = time.perf_counter()
    for step in range(rows):
        log.add_row({**row, "env_steps": step})
    seconds = (time.perf_counter() - start) / rows
    log.close()
    return seconds


def same_agent(a: Path, b: Path) -> bool:
    wa, wb = (torch.load(d / "policy.pt", weights_only=True) for d in (a, b))
    logs = [pd.read_csv(d / "train_log.csv").drop(columns="wall_time") for d in (a, b)]
    return all(torch.equal(wa[k], wb[k]) for k in wa) and logs[0].equals(logs[1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=40_000)
    parser.add_argument("--turns", type=int, default=3)
    args = parser.parse_args()
    print(f"{args.steps:,} env steps a training, {args.turns} turns; seconds of the training loop")
    print("| log_every | rows | without (baseline) | with TensorBoard | with / without |")
    print("|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        per_row = []
        for log_every in (5000, 500):
            times: dict[str, list[float]] = {"without": [], "with": []}
            for turn in range(args.turns):
                for mode in (("without", "with") if turn % 2 == 0 else ("with", "without")):
                    out = root / f"{log_every}-{turn}-{mode}"
                    board = root / f"board-{log_every}-{turn}" if mode == "with" else None
                    times[mode].append(run(args.steps, log_every, out, board))
                if not same_agent(root / f"{log_every}-{turn}-without",
                                  root / f"{log_every}-{turn}-with"):
                    raise SystemExit("TensorBoard logging changed the training")
            ratios = np.divide(times["with"], times["without"])
            print(f"| {log_every:,} | {args.steps // log_every} | "
                  f"{np.mean(times['without']):.1f} | {np.mean(times['with']):.1f} | "
                  f"{ratios.mean():.3f} (per turn {', '.join(f'{r:.3f}' for r in ratios)}) |")
            per_row.append(np.mean(times["without"]) / (args.steps // log_every))
        cost = row_seconds(root)
        print(f"one row of scalars: {1e3 * cost:.3f} ms, against "
              + ", ".join(f"{s:.2f} s of training between rows at log_every {e:,} "
                          f"({100 * cost / s:.3f} %)" for e, s in zip((5000, 500), per_row)))


if __name__ == "__main__":
    main()
