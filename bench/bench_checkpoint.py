"""Checkpoint writes: one agent's state at the default budget, as `agent.checkpoint` saves it
(numpy arrays stored as tensors), beside the baseline, ``torch.save`` of the same state with
its arrays pickled (before commit 01a0c50, 2026-12-17). Both through
``navdoe.atomic.write_with`` (fsync).

    .venv/bin/python bench/bench_checkpoint.py            # 100k-transition replay, 5 turns

Prints seconds per agent checkpoint for each and their ratio, and checks that the state loads
back identical.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from functools import partial
from pathlib import Path

import numpy as np
import torch

from agent import checkpoint as ckpt
from agent.config import TrainConfig
from navdoe.atomic import write_with


def agent_state(rows: int, width: int) -> dict:
    """A state shaped like one agent's: a full replay buffer, weights and Adam moments."""
    g = np.random.default_rng(0)
    params = 16 * 1000
    return {
        "replay": {"data": g.random((rows, width), dtype=np.float32), "pos": 0, "size": rows},
        "dqn": {"online": torch.randn(params), "adam_exp_avg": [torch.randn(params)]},
        "torch_rng": torch.get_rng_state(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--turns", type=int, default=5)
    args = parser.parse_args()
    cfg = TrainConfig()
    width = 2 * (cfg.env.lidar.n_beams + 3) + 3  # obs, next_obs, action, reward, done
    state = agent_state(cfg.dqn.buffer_size, width)
    times = {"tensors": 0.0, "pickled arrays (baseline)": 0.0}
    with tempfile.TemporaryDirectory() as tmp:
        for turn in range(args.turns + 1):
            start = time.perf_counter()
            ckpt.save_checkpoints([tmp], [state], step=turn + 1)
            mid = time.perf_counter()
            write_with(Path(tmp) / "baseline.pt", partial(torch.save, {"format": 1, **state}))
            end = time.perf_counter()
            if turn:  # the first turn warms the page cache and imports
                times["tensors"] += mid - start
                times["pickled arrays (baseline)"] += end - mid
        back = ckpt.load_checkpoint(tmp, args.turns + 1)
    if not np.array_equal(back["replay"]["data"], state["replay"]["data"]):
        raise SystemExit("the checkpoint did not load back identical")
    mb = state["replay"]["data"].nbytes / 1e6
    new, old = (times[k] / args.turns for k in times)
    print(f"one agent's checkpoint ({mb:.1f} MB replay): {new:.3f} s as tensors, "
          f"{old:.3f} s with pickled arrays (baseline): x{old / new:.1f}")


if __name__ == "__main__":
    main()
