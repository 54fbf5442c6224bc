"""How well the map's tracker (nav/moving.py) finds moving returns, against the simulator's truth.

    .venv/bin/python bench/bench_moving.py RUN                  # a trained `doe train` folder
    .venv/bin/python bench/bench_moving.py RUN --lags 1 2 3 --worlds 200 --steps 120

Drives ``--worlds`` worlds of ``--scenario`` (E2-4) with the agent of RUN under the map planner
and the shield (``--set`` as for ``doe evaluate``), and at every step flags the returns of the
shield's 360-sample scan within ``nav.moving_range`` with a :class:`nav.moving.MovingReturns`
per ``--lags`` value, all fed the same scans. A return is a disc's when it lies within 4 cm of
a disc's surface. Prints, per lag, the share of the discs' returns flagged (recall) and of the
static returns flagged (false alarms), and the tracker's time per world and scan.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from agent.config import parse_set_options, resolve_config
from agent.envs import batched_env
from agent.evaluate import agent_policy, eval_env_config
from agent.policy import load_policy
from nav import navigated
from nav.moving import MovingReturns
from sim.lidar import beam_angles

ON_DISC = 0.04  # m from a disc's surface: the return is the disc's


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run")
    parser.add_argument("--scenario", default="E2-4")
    parser.add_argument("--worlds", type=int, default=200)
    parser.add_argument("--steps", type=int, default=120)
    parser.add_argument("--lags", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--set", nargs="*", default=["nav.shield=true"])
    args = parser.parse_args()
    net, saved = load_policy(args.run)
    overrides = {"nav.planner": "map"} | parse_set_options(args.set)
    cfg = resolve_config(saved.model_dump(mode="json"), overrides, source="bench_moving")
    n, beams = args.worlds, cfg.nav.shield_beams
    env = batched_env(args.scenario, n, eval_env_config(cfg), [cfg.reward], [12345])
    act = navigated(agent_policy(net, cfg), cfg.nav, first_episode_only=True)(env)
    angles, rows = beam_angles(beams), np.arange(n)
    reach = cfg.nav.moving_range
    trackers = {
        lag: MovingReturns(n, angles, cfg.env.lidar.range_max, reach, lag) for lag in args.lags
    }
    counts = {lag: np.zeros((2, 2)) for lag in args.lags}  # truth (static, disc) x flagged
    seconds = dict.fromkeys(args.lags, 0.0)
    obs, _ = env.reset()
    warm = MovingReturns(n, angles, cfg.env.lidar.range_max, reach, 1)  # compiles the kernel
    for _ in range(2):
        warm.flags(rows, env.robot_pose, env.worlds.dense_scan(rows, beams))
    for step in range(args.steps):
        pose, ranges = env.robot_pose, env.worlds.dense_scan(rows, beams)
        fresh = np.flatnonzero(env.episode_steps == 0)
        a = pose[:, 2:3] + angles
        hx, hy = pose[:, 0:1] + ranges * np.cos(a), pose[:, 1:2] + ranges * np.sin(a)
        disc = env.obstacle_positions
        gap = np.hypot(hx[..., None] - disc[:, None, :, 0], hy[..., None] - disc[:, None, :, 1])
        truth = (gap - env.obstacle_radii).min(axis=-1) < ON_DISC
        near = ranges < reach
        for lag, tracker in trackers.items():
            tracker.forget(fresh)
            start = time.perf_counter()
            flags = tracker.flags(rows, pose, ranges)
            seconds[lag] += time.perf_counter() - start
            if step >= max(args.lags):
                for t in (0, 1):
                    for f in (0, 1):
                        counts[lag][t, f] += ((truth == t) & (flags == f) & near).sum()
        obs, *_ = env.step(act(obs, env))
    print(f"{args.scenario}: {n} worlds x {args.steps} steps, returns within {reach} m")
    print("| lag (control periods) | discs' returns flagged | static returns flagged "
          "| us per world-scan |")
    print("|---:|---:|---:|---:|")
    for lag, c in counts.items():
        recall, false = 100 * c[1, 1] / c[1].sum(), 100 * c[0, 1] / c[0].sum()
        per_scan = 1e6 * seconds[lag] / (n * args.steps)
        print(f"| {lag} | {recall:.0f} % | {false:.2f} % | {per_scan:.1f} |")


if __name__ == "__main__":
    main()
