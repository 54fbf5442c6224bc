"""Learning-quality ablations: success on `test` (3 x 1000 episodes) and wall time per variant.

    .venv/bin/python bench/learning.py                          # every variant in VARIANTS
    .venv/bin/python bench/learning.py --only a10-best a10-mid  # a few of them
    .venv/bin/python bench/learning.py --out runs/learning      # keep the trained runs
    .venv/bin/python bench/learning.py --only defaults te16 b128 --seeds 8   # 8 seeds each
    .venv/bin/python bench/learning.py --only h64-best h48-best --seeds 5 --maze   # + the probe

Variants that share their dqn/train settings and action/observation sizes are trained as one
pack (``train_many``), the cheapest way to run several; a pack's wall time is shared by its
agents, so the table prints the pack's time and the time per agent. Every variant starts from
TrainConfig's defaults and changes only the keys it lists; ``--maze`` gives each agent the
default study's probe (E1-1 and E2-4 under the map planner and the shield) and prints its
success beside `test`'s.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from agent.config import TrainConfig, resolve_config
from agent.train import train_many

BEST = {"reward.a1": 0.5, "reward.a2": 20, "reward.a3": 0.01, "reward.a4": 2, "reward.a5": 0.1}
MIDPOINT = {
    "reward.a1": 0.255,
    "reward.a2": 10.5,
    "reward.a3": 0.255,
    "reward.a4": 1.5,
    "reward.a5": 1.05,
}
TEN_ACTIONS = {"env.linear_speeds": [0.11, 0.22]}  # x the 5 default turn rates
R05 = {"reward.detection_radius": 0.5}
FULL_RANGE = {"reward.detection_radius": None}  # r3/r4 over the LiDAR's whole range
WORST = {"reward.a1": 0.01, "reward.a2": 1, "reward.a3": 0.5, "reward.a4": 1, "reward.a5": 2}
TE4 = {"dqn.train_every": 4}

# name -> dotted overrides of TrainConfig's defaults, in the priority order.
VARIANTS: dict[str, dict[str, Any]] = {
    "a5-best": {**FULL_RANGE, **BEST, "env.linear_speeds": [0.15]},
    "a10-best": {**FULL_RANGE, **BEST, **TEN_ACTIONS},
    "a10-best-r05": {**BEST, **TEN_ACTIONS, **R05},
    "a10-mid": {**FULL_RANGE, **MIDPOINT, **TEN_ACTIONS},
    "a10-mid-r05": {**MIDPOINT, **TEN_ACTIONS, **R05},
    "a10-worst": {**FULL_RANGE, **WORST, **TEN_ACTIONS},
    "a10-worst-r05": {**WORST, **TEN_ACTIONS, **R05},
    "a10-best-r05-s1": {**BEST, **TEN_ACTIONS, **R05, "seed": 1},
    "a10-mid-r05-s1": {**MIDPOINT, **TEN_ACTIONS, **R05, "seed": 1},
    "a10-best-r05-600k": {**BEST, **TEN_ACTIONS, **R05, "train.total_steps": 600_000},
    "a10-mid-r05-600k": {**MIDPOINT, **TEN_ACTIONS, **R05, "train.total_steps": 600_000},
    # corners of the paper's ranges under the new defaults (10 actions, 0.5 m radius)
    "a10-r05-hi-a3": {**BEST, **TEN_ACTIONS, **R05, "reward.a3": 0.5},
    "a10-r05-lo-a2": {**BEST, **TEN_ACTIONS, **R05, "reward.a2": 1},
    "a10-r05-hi-a5": {**BEST, **TEN_ACTIONS, **R05, "reward.a5": 2},
    "a10-r05-lo-a1a4": {**BEST, **TEN_ACTIONS, **R05, "reward.a1": 0.01, "reward.a4": 1},
    "a10-te4-best": {**FULL_RANGE, **BEST, **TEN_ACTIONS, **TE4},
    "a10-te4-best-r05": {**BEST, **TEN_ACTIONS, **TE4, **R05},
    "a10-te4-mid-r05": {**MIDPOINT, **TEN_ACTIONS, **TE4, **R05},
    "a10-te4-best-s1": {**FULL_RANGE, **BEST, **TEN_ACTIONS, **TE4, "seed": 1},
    # cheaper updates under today's defaults (the midpoint weights): half the FLOPs each
    "defaults": {},
    "te16": {"dqn.train_every": 16},
    "b128": {"dqn.batch_size": 128},
    # narrower networks (fewer FLOPs per update) at the default study's recommendation and at
    # the midpoint
    **{f"h{h}-{name}": {**weights, "dqn.hidden": [h, h]}
       for h in (64, 48, 32) for name, weights in (("best", BEST), ("mid", MIDPOINT))},
}
MAZE = {"probes": {"maze": {"scenarios": ["E1-1", "E2-4"], "episodes": 100}}}  # --maze


def _pack_key(config: TrainConfig) -> str:
    """Configs with equal keys may share a pack."""
    env = config.env
    shape = (len(env.linear_speeds) * len(env.angular_rates), env.lidar.n_beams)
    return json.dumps([config.dqn.model_dump(), config.train.model_dump(), shape])


def run(names: list[str], out: Path, seeds: int | None = None, maze: bool = False
        ) -> list[dict[str, Any]]:
    """Train every named variant (over seeds 0..``seeds``-1 if given; packed where possible; with
    ``maze``, probed in the mazes) and return one table row per trained agent."""
    base = MAZE if maze else {}
    if seeds is None:
        configs = {n: resolve_config(base, VARIANTS[n], source="bench/learning.py") for n in names}
    else:
        configs = {f"{n}-s{k}": resolve_config(base, {**VARIANTS[n], "seed": k},
                                               "bench/learning.py")
                   for n in names for k in range(seeds)}
    packs: dict[str, list[str]] = {}
    for n, c in configs.items():
        packs.setdefault(_pack_key(c), []).append(n)
    rows = []
    for members in packs.values():
        print(f"training pack {members} ...", flush=True)
        start = time.perf_counter()
        results = train_many([configs[n] for n in members], [out / n for n in members])
        wall = time.perf_counter() - start
        for n, res in zip(members, results):
            rates = res.evaluation.repeats.success_rate
            c = configs[n]
            rows.append(
                {
                    "variant": n if seeds is None else n.rsplit("-s", 1)[0],
                    "seed": c.seed,
                    "a": tuple(c.reward.weights()),
                    "steps": c.train.total_steps,
                    "repeats": " / ".join(f"{r:.1f}" for r in rates),
                    "success": float(rates.mean()),
                    "maze": (float(100 * res.probes.successes.sum() / res.probes.episodes.sum())
                             if maze else math.nan),
                    "pack": len(members),
                    "pack_wall_s": wall,
                    "wall_per_agent_s": wall / len(members),
                }
            )
            print(f"  {n}: {res.evaluation.summary()}", flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", choices=list(VARIANTS), default=list(VARIANTS))
    parser.add_argument("--out", type=Path, default=None, help="keep the runs here")
    parser.add_argument("--seeds", type=int, default=None, help="train each variant at seeds "
                        "0..N-1 (instead of its own seed) and print mean and spread")
    parser.add_argument("--maze", action="store_true", help="probe every agent in E1-1 and "
                        "E2-4 (100 episodes each, map planner + shield)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        rows = run(args.only, args.out or Path(tmp), args.seeds, args.maze)
    print("\n| variant | seed | a | steps | success % (repeats) | maze % | pack | wall s (per "
          "agent) |")
    print("|---|---:|---|---:|---|---:|---:|---:|")
    for r in rows:
        print(
            f"| {r['variant']} | {r['seed']} | {r['a']} | {r['steps']:,} | "
            f"**{r['success']:.1f}** ({r['repeats']}) | {r['maze']:.1f} | {r['pack']} | "
            f"{r['pack_wall_s']:.0f} ({r['wall_per_agent_s']:.0f}) |"
        )
    if args.seeds:
        print("\n| variant | response | over seeds (mean +- sd) | per seed |\n|---|---|---:|---|")
        for name in args.only:
            for response in ("success", "maze") if args.maze else ("success",):
                rates = [r[response] for r in rows if r["variant"] == name]
                sd = statistics.stdev(rates) if len(rates) > 1 else float("nan")
                print(f"| {name} | {response} % | **{statistics.mean(rates):.1f} +- {sd:.1f}** | "
                      f"{', '.join(f'{x:.1f}' for x in rates)} |")


if __name__ == "__main__":
    main()
