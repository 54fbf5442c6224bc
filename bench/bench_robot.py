"""Robot-side speed: one control decision (LDS-01 scan -> twist) with the numpy forward against the
same forward in torch (the baseline the robot avoids), and bag record / replay throughput.

    .venv/bin/python bench/bench_robot.py
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from agent.config import TrainConfig
from agent.network import QNetwork
from agent.policy import save_policy
from robot.decision import Decider
from robot.export import export, load_policy_folder
from robot.record import record
from robot.replay import replay
from robot.scan import Scan, beam_ranges

NEATO = Path(__file__).resolve().parents[1] / "tests/data/bags/neato_drive_square"


def per_call(fn, repeat: int = 2000) -> float:
    """Median seconds per call over ``repeat`` calls (in 10 batches)."""
    times = []
    for _ in range(10):
        t = time.perf_counter()
        for _ in range(repeat // 10):
            fn()
        times.append((time.perf_counter() - t) / (repeat // 10))
    return float(np.median(times))


def main() -> None:
    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory(prefix="bench_robot_") as tmp:
        run(Path(tmp))


def run(tmp: Path) -> None:
    torch.manual_seed(0)
    net = QNetwork(27, 5, [64, 64]).eval()
    save_policy(tmp / "train", net.state_dict(), TrainConfig())
    export(tmp / "train", tmp / "export")
    policy, meta = load_policy_folder(tmp / "export")

    rng = np.random.default_rng(0)
    ranges = rng.uniform(0.12, 4.0, 360)
    ranges[rng.random(360) < 0.2] = np.inf
    scan = Scan(ranges, 0.0, 2 * math.pi / 360, 0.12, 3.5)
    decider = Decider(policy, meta, (2.0, 1.0))
    decider.on_scan(scan, 0.0)
    decider.on_odometry((0.5, 0.5, 0.3), 0.0)
    obs = decider.observation()
    obs_t = torch.from_numpy(obs)

    def torch_forward() -> None:
        with torch.no_grad():
            net(obs_t).argmax()

    t_beams = per_call(lambda: beam_ranges(scan, np.asarray(meta.beam_angles)))
    t_numpy = per_call(lambda: policy.act(obs))
    t_torch = per_call(torch_forward)
    t_decide = per_call(lambda: decider.decide(0.0))
    print("one decision (360-sample scan, 24 beams, 27-64-64-5 MLP), single thread:")
    print(f"  scan -> beams        {t_beams * 1e6:8.1f} us")
    print(f"  forward, numpy       {t_numpy * 1e6:8.1f} us")
    print(f"  forward, torch       {t_torch * 1e6:8.1f} us   (baseline)")
    print(f"  numpy / torch        {t_numpy / t_torch:8.2f} x")
    print(
        f"  Decider.decide       {t_decide * 1e6:8.1f} us = {t_decide / meta.control_period:.1e} "
        f"of the {meta.control_period} s control period"
    )

    t = time.perf_counter()
    res = record(tmp / "export", tmp / "train_bag", scenario="train", seed=1, max_steps=200)
    t_rec = time.perf_counter() - t
    print(
        f"record: {len(res.actions) + 1} states of 'train' in {t_rec:.2f} s "
        f"= {(len(res.actions) + 1) / t_rec:.0f} states/s (mcap)"
    )
    t = time.perf_counter()
    out = replay(tmp / "train_bag", tmp / "export", tmp / "train.csv")
    t_rep = time.perf_counter() - t
    print(f"replay: {len(out.rows)} scans in {t_rep:.2f} s = {len(out.rows) / t_rep:.0f} scans/s")
    t = time.perf_counter()
    out = replay(NEATO, tmp / "export", tmp / "neato.csv", goal=(1.0, 0.0))
    t_rep = time.perf_counter() - t
    print(
        f"replay neato_drive_square: {len(out.rows)} scans in {t_rep:.2f} s "
        f"= {len(out.rows) / t_rep:.0f} scans/s; {out.agreement.summary(out.cmd_topic)}"
    )


if __name__ == "__main__":
    main()
