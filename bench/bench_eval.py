"""An evaluation's wall time, today's against the baseline in the same run.

    .venv/bin/python bench/bench_eval.py RUN --scenarios test E2-2 E2-4 --episodes 1000
    .venv/bin/python bench/bench_eval.py --dwa --planner none      # DWA, no trained agent

Every scenario is evaluated four ways with the agent of a `doe train` folder (map planner and
shield by default) or DWA, one repeat of ``--episodes``:

- ``baseline``: the shield's arc clearance as numpy broadcasting (:class:`NumpyArcs`, the code
  before the numba kernel) and every world stepped until the last one ends;
- ``kernel``: the numba kernel (``agent.shield._nearest_gap2``), every world stepped;
- ``dropping``: the kernel, and ended worlds dropped (``agent.evaluate.run_episodes``);
- ``foresight``: as today, the shield's foresight on (``nav.foresight``, nav/scan_motion.py).

The first three have the foresight off; their episodes must come out identical (it says so, or
raises). It prints the wall times, their ratios to the baseline (the foresight's to
``dropping``: what it costs), the share of world-steps that were live (an episode still running)
and the success rates without and with the foresight.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from agent import evaluate as ev
from agent.baselines import DWA
from agent.config import resolve_config
from agent.policy import load_policy
from agent.shield import ScanArcs


class NumpyArcs:
    """``ScanArcs.sample_gap2`` as numpy broadcasting over (N, A, K, P): the baseline."""

    @staticmethod
    def sample_gap2(self, ranges, angles, actions=None, velocity=None):
        assert velocity is None, "the baseline has no foresight"
        ranges = np.asarray(ranges, dtype=np.float64)
        hit = ranges < self.range_max * 0.999
        r = np.where(hit, ranges, 0.0)
        px = np.where(hit, r * np.cos(angles), np.inf)[:, None, None, :]
        py = np.where(hit, r * np.sin(angles), np.inf)[:, None, None, :]
        ax, ay = self.arc_x[None], self.arc_y[None]
        if actions is not None:
            ax, ay = self.arc_x[actions, None], self.arc_y[actions, None]
        return ((ax[..., None] - px) ** 2 + (ay[..., None] - py) ** 2).min(-1)


def timed(policy, config, scenario: str) -> tuple[float, ev.EvalResult]:
    start = time.perf_counter()
    res = ev.evaluate(policy, config, scenario)
    return time.perf_counter() - start, res


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", nargs="?", type=Path, help="a doe train output folder")
    parser.add_argument("--dwa", action="store_true", help="DWA instead of a trained agent")
    parser.add_argument("--scenarios", nargs="+", default=["test", "E2-2", "E2-4"])
    parser.add_argument("--planner", default="map", choices=["none", "map"])
    parser.add_argument("--episodes", type=int, default=1000)
    args = parser.parse_args()
    if not args.dwa and args.run is None:
        parser.error("give a doe train folder, or --dwa")
    overrides = {"eval.episodes": args.episodes, "eval.repeats": 1, "nav.planner": args.planner}
    if args.dwa:
        config = resolve_config({}, overrides, source="bench_eval")
        policy = DWA(config.env)
    else:
        net, saved = load_policy(args.run)
        config = resolve_config(
            saved.model_dump(mode="json"), {**overrides, "nav.shield": True}, source="bench_eval"
        )
        policy = ev.agent_policy(net, config)
    blind = resolve_config(config.model_dump(mode="json"), {"nav.foresight": False})
    blind_policy = policy if args.dwa else ev.agent_policy(net, blind)
    kernel, share = ScanArcs.sample_gap2, ev.COMPACT_SHARE
    ev.evaluate(
        policy,
        config.model_copy(update={"eval": config.eval.model_copy(update={"episodes": 10})}),
        args.scenarios[0],
    )  # compile and load before timing
    print(f"{args.run or 'dwa'}, nav.planner {args.planner}, {args.episodes} episodes x 1 repeat")
    print(
        "| scenario | success % | live world-steps | baseline s | kernel s (ratio) | "
        "dropping s (ratio) | foresight s (x dropping) | success % with foresight |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for scenario in args.scenarios:
        walls, results = [], []
        for arcs, compact in ((NumpyArcs.sample_gap2, 2.0), (kernel, 2.0), (kernel, share)):
            ScanArcs.sample_gap2, ev.COMPACT_SHARE = arcs, compact
            wall, res = timed(blind_policy, blind, scenario)
            walls.append(wall)
            results.append(res.episodes)
        ScanArcs.sample_gap2, ev.COMPACT_SHARE = kernel, share
        for other in results[1:]:
            if not other.equals(results[0]):
                raise SystemExit(f"{scenario}: the episodes differ from the baseline's")
        seeing, res = timed(policy, config, scenario)
        steps = results[0].steps
        live = steps.sum() / (len(steps) * steps.max())
        success = 100 * (results[0].outcome == "success").mean()
        seen = 100 * (res.episodes.outcome == "success").mean()
        print(
            f"| {scenario} | {success:.1f} | {100 * live:.0f} % | {walls[0]:.1f} | "
            f"{walls[1]:.1f} (x{walls[0] / walls[1]:.2f}) | "
            f"{walls[2]:.1f} (x{walls[0] / walls[2]:.2f}) | {seeing:.1f} "
            f"(x{seeing / walls[2]:.2f}) | {seen:.1f} |",
            flush=True,
        )
    print("episodes identical in the three ways without foresight")


if __name__ == "__main__":
    main()
