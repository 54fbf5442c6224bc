"""The navigator: success, SPL and time per scenario with nav.planner none vs map.

    .venv/bin/python bench/bench_nav.py RUN [RUN ...]               # trained `doe train` folders
    .venv/bin/python bench/bench_nav.py RUN --scenarios E1-1 lab --episodes 200 --repeats 1
    .venv/bin/python bench/bench_nav.py --dwa                        # DWA as the local planner
    .venv/bin/python bench/bench_nav.py --train-waypoints runs/wp    # train 3 agents on waypoints

Every agent (or DWA) is evaluated with the protocol of its config (jitter on, by default
3 x 1000 episodes) on every scenario, once reactive (``nav.planner=none``) and once under the
map planner; the table gives the mean success over repeats (and its spread over the agents),
SPL, the evaluation's wall time and the navigator's share of it (time spent in mapping, tracking
moving returns and planning, measured around ``Navigator.rewrite``), less the simulated scanner's
dense scans it asks for (a robot's scanner gives them for free; shown beside it, and shared with
the shield, which would take most of them anyway), and both per world-step (the episodes' steps
summed).

``--parts`` adds the navigator's time by part: the map's tracker of moving returns
(``MovingReturns.flags``), the map's scan update, the plans' cell costs, their searches, the
rest of planning (paths traced, kept or not), path following (progress, waypoint, strayed and
blocked tests), and what is left (the observation rewritten, bookkeeping).

``--train-waypoints DIR`` trains agents (seeds 0-2 at the recommended weights, default budget)
whose observations carry the map planner's waypoint in place of the goal during training too
(:class:`WaypointEnv`; the reward still counts progress to the goal), to compare with agents
trained on the goal.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import sim.world
from agent.baselines import DWA
from agent.config import TrainConfig, parse_set_options, resolve_config
from agent.envs import batched_env
from agent.evaluate import agent_policy, evaluate
from agent.policy import load_policy
from agent.train import train_many
from nav import NavConfig, moving, navigator, occupancy
from nav.planner import GridGraph

SCENARIOS = ["test", "E1-1", "E1-2", "E1-3", "E1-4", "E2-1", "E2-2", "E2-3", "E2-4", "lab"]
NAV_SECONDS = [0.0]
SCAN_SECONDS = [0.0]  # of the navigator's: the simulated scanner's dense scans it asked for
IN_NAV = [False]
PARTS: dict[str, float] = {}  # --parts: seconds by part of the navigator
PART_METHODS: dict[str, list[tuple[type, str]]] = {  # part: methods timed (inside the navigator)
    "tracker": [(moving.MovingReturns, "flags")],
    "map": [(occupancy.OccupancyMap, "update")],
    "costs": [(navigator.MapNavigator, "_cost")],
    "search": [(GridGraph, "search")],
    "plan": [(navigator.MapNavigator, "_plan")],
    "following": [(navigator.MapNavigator, m) for m in ("_strayed", "_advance", "_on_path")],
}


def _timed_part(original, part: str):
    def timed(*args, **kwargs):
        if not IN_NAV[0]:
            return original(*args, **kwargs)
        start = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            PARTS[part] = PARTS.get(part, 0.0) + time.perf_counter() - start

    return timed


def time_parts() -> None:
    """Time the navigator's parts into :data:`PARTS` from now on."""
    for part, methods in PART_METHODS.items():
        for cls, name in methods:
            setattr(cls, name, _timed_part(getattr(cls, name), part))


def parts_row(m: dict[str, float]) -> dict[str, float]:
    """The parts of one measurement, in seconds, the plan's own rest and the navigator's rest
    apart (the plan holds the costs and the search)."""
    p = {k: m.get(k, 0.0) for k in PART_METHODS}
    p["plan"] -= p["costs"] + p["search"]
    p["rest"] = m["nav"] - sum(p.values())
    return p


def _timed_rewrite(original):
    def rewrite(self, obs, env):
        start = time.perf_counter()
        IN_NAV[0] = True
        try:
            return original(self, obs, env)
        finally:
            IN_NAV[0] = False
            NAV_SECONDS[0] += time.perf_counter() - start

    return rewrite


def _timed_scan(original):
    def dense_scan(self, idx, n_beams):
        if not IN_NAV[0]:
            return original(self, idx, n_beams)
        start = time.perf_counter()
        try:
            return original(self, idx, n_beams)
        finally:
            SCAN_SECONDS[0] += time.perf_counter() - start

    return dense_scan


def measure(policy, config: TrainConfig, scenario: str) -> dict[str, float]:
    """Evaluate once; success (mean over repeats), SPL, wall time and the navigator's time."""
    NAV_SECONDS[0] = SCAN_SECONDS[0] = 0.0
    PARTS.clear()
    start = time.perf_counter()
    res = evaluate(policy, config, scenario)
    wall = time.perf_counter() - start
    return {
        "success": float(res.repeats.success_rate.mean()),
        "spl": float(res.repeats.spl.mean()),
        "wall": wall,
        "nav": NAV_SECONDS[0] - SCAN_SECONDS[0],
        "scan": SCAN_SECONDS[0],
        "steps": float(res.episodes.steps.sum()),  # the evaluation's world-steps
        **PARTS,
    }


RECOMMENDED = {"reward.a1": 0.255, "reward.a2": 10.5, "reward.a3": 0.01, "reward.a4": 1.5,
               "reward.a5": 1.05}  # the first `make study`'s recommendation (waypoint runs)


class WaypointEnv:
    """A batched env whose observations carry a navigator's waypoint in place of the goal (the
    episodes' last observations, ``info["final_obs"]``, keep the goal)."""

    def __init__(self, scenario, num_envs, config, rewards, seeds) -> None:
        self.env = batched_env(scenario, num_envs, config, rewards, seeds)
        self.navigator = navigator.Navigator(None, NavConfig(planner="map"), self.env)

    def __getattr__(self, name):
        return getattr(self.env, name)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return self.navigator.rewrite(obs, self.env), info

    def step(self, actions):
        obs, reward, terminated, truncated, info = self.env.step(actions)
        return self.navigator.rewrite(obs, self.env), reward, terminated, truncated, info


def train_waypoints(out: Path) -> None:
    """Train seeds 0-2 at the recommended weights on waypoints, as one pack."""
    configs = [resolve_config({}, {**RECOMMENDED, "seed": s, "eval.episodes": 200,
                                   "eval.repeats": 1}) for s in range(3)]
    start = time.perf_counter()
    results = train_many(configs, [out / f"rec-s{s}" for s in range(3)], make_env=WaypointEnv)
    print(f"trained 3 agents on waypoints in {time.perf_counter() - start:.0f} s")
    for s, res in enumerate(results):
        print(f"  rec-s{s}: {res.evaluation.summary()}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="*", type=Path, help="doe train output folders")
    parser.add_argument("--dwa", action="store_true", help="also DWA as the local planner")
    parser.add_argument("--scenarios", nargs="+", default=SCENARIOS)
    parser.add_argument("--planners", nargs="+", default=["none", "map"])
    parser.add_argument("--episodes", type=int, default=None, help="override eval.episodes")
    parser.add_argument("--repeats", type=int, default=None, help="override eval.repeats")
    parser.add_argument("--set", nargs="*", default=[], help="more key=value overrides (nav.*)")
    parser.add_argument("--parts", action="store_true", help="the navigator's time by part")
    parser.add_argument("--train-waypoints", type=Path, default=None, help="train into DIR")
    args = parser.parse_args()
    if args.train_waypoints:
        train_waypoints(args.train_waypoints)
        return
    navigator.Navigator.rewrite = _timed_rewrite(navigator.Navigator.rewrite)
    sim.world.Worlds._dense_scan = _timed_scan(sim.world.Worlds._dense_scan)
    if args.parts:
        time_parts()
    overrides = parse_set_options(args.set)
    if args.episodes:
        overrides["eval.episodes"] = args.episodes
    if args.repeats:
        overrides["eval.repeats"] = args.repeats
    agents = []
    for run in args.runs:
        net, saved = load_policy(run)
        agents.append((str(run), net, saved))
    if args.dwa:
        base = resolve_config({}, {}, source="bench_nav")
        agents.append(("dwa", DWA(base.env), base))
    rows = {}
    for name, policy, saved in agents:
        for planner in args.planners:
            config = resolve_config(
                saved.model_dump(mode="json"),
                {**overrides, "nav.planner": planner},
                source="bench_nav",
            )
            act = policy if name == "dwa" else agent_policy(policy, config)
            for scenario in args.scenarios:
                m = measure(act, config, scenario)
                kind = "dwa" if name == "dwa" else "dqn"
                rows.setdefault((kind, planner, scenario), []).append(m)
                print(
                    f"{name} {planner} {scenario}: {m['success']:.1f} % SPL {m['spl']:.3f} "
                    f"wall {m['wall']:.1f} s nav {m['nav']:.1f} s (+ scans {m['scan']:.1f} s)",
                    flush=True,
                )
    print("\n| local planner | nav.planner | " + " | ".join(args.scenarios) + " |")
    print("|---|---|" + "---:|" * len(args.scenarios))
    for kind in ("dqn", "dwa"):
        for planner in args.planners:
            cells = []
            for scenario in args.scenarios:
                ms = rows.get((kind, planner, scenario))
                if not ms:
                    continue
                s = np.array([m["success"] for m in ms])
                spread = f" ± {s.std(ddof=1):.1f}" if len(s) > 1 else ""
                cells.append(f"{s.mean():.1f}{spread}")
            if cells:
                print(f"| {kind} | {planner} | " + " | ".join(cells) + " |")
    print("\n| local planner | nav.planner | scenario | SPL | eval wall s | navigator s (share) "
          "| its scanner's s (share) | world-steps | us a step: eval, navigator |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|")
    for (kind, planner, scenario), ms in rows.items():
        wall, nav = np.mean([m["wall"] for m in ms]), np.mean([m["nav"] for m in ms])
        scan, spl = np.mean([m["scan"] for m in ms]), np.mean([m["spl"] for m in ms])
        steps = np.mean([m["steps"] for m in ms])
        print(
            f"| {kind} | {planner} | {scenario} | {spl:.3f} | {wall:.1f} | "
            f"{nav:.1f} ({100 * nav / wall:.0f} %) | {scan:.1f} ({100 * scan / wall:.0f} %) | "
            f"{steps:,.0f} | {1e6 * wall / steps:.1f}, {1e6 * nav / steps:.1f} |"
        )
    if args.parts:
        names = [*PART_METHODS, "rest"]
        print("\nThe navigator's seconds by part (share of the evaluation's wall time):\n")
        print("| local planner | nav.planner | scenario | " + " | ".join(names) + " |")
        print("|---|---|---|" + "---:|" * len(names))
        for (kind, planner_name, scenario), ms in rows.items():
            if planner_name == "none":
                continue
            wall = np.mean([m["wall"] for m in ms])
            part = {k: np.mean([parts_row(m)[k] for m in ms]) for k in names}
            cells = [f"{part[k]:.2f} ({100 * part[k] / wall:.0f} %)" for k in names]
            print(f"| {kind} | {planner_name} | {scenario} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
