"""The navigator's planning step against its scipy baseline, on the maps a navigator builds.

    .venv/bin/python bench/bench_planner.py                 # E2-2, 100 worlds, 3 rounds
    .venv/bin/python bench/bench_planner.py --scenario E1-3 --worlds 200

Drives DWA under the map planner through ``--steps`` steps of ``--worlds`` worlds, keeping each
replan's inputs (cost grids, goal, robot cells). Then times, on exactly those replans:

- baseline: what the navigator did before (one scipy ``csgraph.dijkstra`` over the whole grid
  per replanning world on a fixed graph, edge weights gathered per world, and
  ``ndimage.distance_transform_edt`` for the obstacle distances);
- ours: ``GridGraph.search`` with the robot's cell as A* target and ``GridGraph.near_distance``
  (numba).

Prints microseconds per replanning world for each part and the speed-up (a ratio measured in the
same run), after checking that both give the same cost to go at every robot cell.

``--incremental`` measures instead what an incremental planner (D* Lite, LPA*) could save: between
a world's consecutive replans in one episode, how many cells' cost to go (a Dijkstra over each
whole map) changed among those no farther from the goal than the robot (the cells a search
toward the robot needs), against how many cells the A* settles afresh. An incremental planner
must at least revisit the changed cells, each dearer than an A* settle (its neighbours' costs
recomputed).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

import sim
from agent.baselines import DWA
from agent.config import resolve_config
from agent.evaluate import eval_env_config
from nav import NavConfig, Navigator
from nav.planner import GridGraph


class ScipyGrid:
    """The old planner: the grid's neighbour graph in CSR form, one scipy Dijkstra per grid."""

    def __init__(self, graph: GridGraph) -> None:
        h, w = graph.shape
        idx = np.arange(h * w).reshape(h, w)
        src, dst, length = [], [], []
        for di, dj, ln in zip(graph.di, graph.dj, graph.length):
            i, j = np.meshgrid(np.arange(max(0, -di), h - max(0, di)),
                               np.arange(max(0, -dj), w - max(0, dj)), indexing="ij")
            src.append(idx[i, j].ravel())
            dst.append(idx[i + di, j + dj].ravel())
            length.append(np.full(i.size, ln))
        src, dst, length = (np.concatenate(a) for a in (src, dst, length))
        order = np.argsort(src, kind="stable")
        self.src, self.dst, self.length = src[order], dst[order], length[order]
        indptr = np.searchsorted(self.src, np.arange(h * w + 1))
        self.graph = csr_matrix((self.length.copy(), self.dst.astype(np.int32),
                                 indptr.astype(np.int32)), shape=(h * w, h * w))

    def search(self, cost: np.ndarray, goals: np.ndarray) -> np.ndarray:
        weight = self.length * 0.5 * (cost[:, self.src] + cost[:, self.dst])
        dist = np.empty(cost.shape)
        for i, goal in enumerate(goals):
            self.graph.data = weight[i]
            dist[i] = dijkstra(self.graph, indices=int(goal))
        return dist


def record(scenario: str, worlds: int, steps: int) -> tuple[Navigator, list]:
    """Replans of DWA under the map planner: (occupied grids, cost grids, goals, starts, worlds,
    the worlds' episode counts)."""
    config = resolve_config({}, {"nav.planner": "map"}, source="bench_planner")
    env_config = eval_env_config(config)
    env = sim.BatchedNavEnv(scenario, num_envs=worlds, config=env_config, seed=7)
    nav = Navigator(DWA(env_config), NavConfig(planner="map"), env)
    replans = []
    plan = nav._plan

    def keep(idx, pose, keep_cheap=None):
        cost = nav._cost(idx)
        start = nav.graph.cells(pose[idx, 0], pose[idx, 1])
        cost[np.arange(len(idx)), start] = 1.0
        replans.append((nav.map.occupied[idx], cost, np.full(len(idx), nav.goal_cell), start,
                        idx.copy(), nav._episodes[idx].copy()))
        plan(idx, pose, keep_cheap)

    nav._plan = keep
    obs, _ = env.reset()
    for _ in range(steps):
        obs, *_ = env.step(nav(obs, env))
    return nav, replans


def incremental(graph, replans: list) -> None:
    """Print how much of the cost to go changes between a world's consecutive replans."""
    last: dict[int, tuple[int, np.ndarray]] = {}  # world: (episode, cost to go of its last plan)
    changed, needed, settled = [], [], []
    for _, cost, goals, start, worlds, episodes in replans:
        full, _ = graph.search(cost, goals)
        ahead, _ = graph.search(cost, goals, targets=start)
        settled += list(np.isfinite(ahead).sum(axis=1))
        for q, (w, e) in enumerate(zip(worlds, episodes)):
            before = last.get(int(w))
            if before is not None and before[0] == e:
                near = full[q] <= full[q, start[q]]
                same = (full[q] == before[1]) | (np.isinf(full[q]) & np.isinf(before[1]))
                changed.append(int((near & ~same).sum()))
                needed.append(int(near.sum()))
            last[int(w)] = (int(e), full[q])
    print(f"  {len(changed)} replans after one in the same episode: cells no farther from the "
          f"goal than the robot {np.mean(needed):.0f}, of them with a new cost to go "
          f"{np.mean(changed):.0f} (median {np.median(changed):.0f}, "
          f"{100 * np.sum(changed) / np.sum(needed):.0f} %); the A* reaches {np.mean(settled):.0f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="E2-2")
    parser.add_argument("--worlds", type=int, default=100)
    parser.add_argument("--steps", type=int, default=120)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--incremental", action="store_true",
                        help="what an incremental planner could save, instead of timings")
    args = parser.parse_args()
    nav, replans = record(args.scenario, args.worlds, args.steps)
    graph, old = nav.graph, ScipyGrid(nav.graph)
    if args.incremental:
        print(f"{args.scenario}: {args.worlds} worlds x {args.steps} steps")
        incremental(graph, replans)
        return
    reach = nav.blocked_radius + nav.config.safety_margin
    count = sum(len(r[3]) for r in replans)
    rows = np.concatenate([np.arange(len(r[3])) for r in replans])
    for occupied, cost, goals, start, *_ in replans:  # the same cost to go at every robot cell
        ours, _ = graph.search(cost, goals, targets=start)
        ref = old.search(cost, goals)
        k = np.arange(len(start))
        np.testing.assert_allclose(ours[k, start], ref[k, start], rtol=1e-9)
        edt = ndimage.distance_transform_edt(
            ~occupied.reshape(-1, *graph.shape), sampling=(1e9, graph.cell, graph.cell)
        ).reshape(len(start), -1)
        near = graph.near_distance(occupied, reach)
        np.testing.assert_allclose(near, np.where(edt < reach, edt, np.inf))
    timings = {}
    for name, run in {
        "search: scipy dijkstra (whole grid)": lambda r: old.search(r[1], r[2]),
        "search: ours (A* to the robot)": lambda r: graph.search(r[1], r[2], targets=r[3]),
        "distances: scipy EDT": lambda r: ndimage.distance_transform_edt(
            ~r[0].reshape(-1, *graph.shape), sampling=(1e9, graph.cell, graph.cell)),
        "distances: ours (near cells)": lambda r: graph.near_distance(r[0], reach),
    }.items():
        best = np.inf
        for _ in range(args.rounds):
            start = time.perf_counter()
            for r in replans:
                run(r)
            best = min(best, time.perf_counter() - start)
        timings[name] = best / count * 1e6
    print(f"{args.scenario}: {count} replanning worlds over {len(replans)} replans "
          f"({args.worlds} worlds x {args.steps} steps; {rows.max() + 1} worlds at most at once)")
    for name, us in timings.items():
        print(f"  {name:38s} {us:8.1f} us per world")
    names = list(timings)
    print(f"  search speed-up x{timings[names[0]] / timings[names[1]]:.1f}, "
          f"distances x{timings[names[2]] / timings[names[3]]:.1f}")


if __name__ == "__main__":
    main()
