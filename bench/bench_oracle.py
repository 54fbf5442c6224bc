"""The privileged oracle's evaluation time: the numba search against the numpy baseline.

    .venv/bin/python bench/bench_oracle.py              # test and E2-4, 300 episodes
    .venv/bin/python bench/bench_oracle.py --scenarios test --episodes 1000 --repeats 3

``doe report`` and ``doe train`` evaluate the oracle (agent/baselines.py) on the study's
protocol. Each scenario is evaluated twice with the same protocol: by ``Oracle`` (a pruned
depth-first search in numba) and by :class:`NumpyOracle`, the code before it (every one of the
3,210 action prefixes per world and step as numpy arrays). Their episodes must come out
identical (it says so, or raises); it prints both wall times and their ratio.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from agent.baselines import Oracle
from agent.config import resolve_config
from agent.evaluate import evaluate
from sim import kinematics


class NumpyOracle(Oracle):
    """The oracle's search as numpy arrays over worlds x action prefixes: the baseline."""

    def __post_init__(self) -> None:
        super().__post_init__()
        n = len(self.inc.chord)
        choices = np.stack(np.meshgrid(*[np.arange(n)] * len(self.segments), indexing="ij"))
        choices = choices.reshape(len(self.segments), -1).T
        sequences = np.repeat(choices, self.segments, axis=1)
        self.actions, self.parents = [], []  # step k: each prefix's action and parent prefix
        previous = np.zeros((1, 0), dtype=np.intp)
        for k in range(sequences.shape[1]):
            prefixes = np.unique(sequences[:, : k + 1], axis=0)
            index = {tuple(p): i for i, p in enumerate(previous)}
            self.parents.append(np.array([index[tuple(p[:k])] for p in prefixes]))
            self.actions.append(prefixes[:, k])
            previous = prefixes
        self.sequences = previous

    def __call__(self, obs: np.ndarray, env) -> np.ndarray:
        cfg, worlds = self.config, env.worlds
        pose = worlds.robot_pose
        x, y, th = (pose[:, k : k + 1] for k in range(3))
        radii = worlds.scenario.moving.radii + cfg.robot.radius + self.margin
        goal = worlds.scenario.goal
        never = len(self.actions) + 1
        first_hit = first_goal = np.full((len(pose), 1), never)
        for k, (parent, action) in enumerate(zip(self.parents, self.actions)):
            x, y, th = kinematics.advance(
                x[:, parent], y[:, parent], th[:, parent], self.inc, action
            )
            first_hit, first_goal = first_hit[:, parent], first_goal[:, parent]
            hit = worlds.scenario.geometry.clearance(x, y) < cfg.robot.radius + self.wall_margin
            if len(radii):
                pos, _ = worlds.predict_obstacles((k + 1) * cfg.dt)
                dx = x[..., None] - pos[:, None, :, 0]
                dy = y[..., None] - pos[:, None, :, 1]
                hit |= (dx * dx + dy * dy < radii**2).any(-1)
            at_goal = np.hypot(goal[0] - x, goal[1] - y) < cfg.goal_radius
            first_hit = np.where(hit & (first_hit == never), k, first_hit)
            first_goal = np.where(at_goal & (first_goal == never) & (first_hit > k), k, first_goal)
        score = np.where(
            first_goal < never,
            -1e6 + first_goal,
            np.where(first_hit < never, 1e6 - first_hit, self._map(worlds.scenario)[0].cost(x, y)),
        )
        return self.sequences[score.argmin(-1), 0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=["test", "E2-4"])
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    config = resolve_config({}, {"eval.episodes": args.episodes, "eval.repeats": args.repeats})
    evaluate(Oracle(config.env), resolve_config({}, {"eval.episodes": 4, "eval.repeats": 1}))
    print(f"{args.repeats} x {args.episodes} episodes per scenario\n")
    print("| scenario | success | numpy (baseline) | numba search | ratio |")
    print("|---|---:|---:|---:|---:|")
    for scenario in args.scenarios:
        times, results = [], []
        for planner in (NumpyOracle, Oracle):
            start = time.perf_counter()
            results.append(evaluate(planner(config.env), config, scenario))
            times.append(time.perf_counter() - start)
        if not results[0].episodes.equals(results[1].episodes):
            raise AssertionError(f"{scenario}: the two oracles' episodes differ")
        rate = results[1].repeats.success_rate.mean()
        print(f"| {scenario} | {rate:.1f} % | {times[0]:.1f} s | {times[1]:.1f} s "
              f"| x{times[0] / times[1]:.1f} |")  # fmt: skip
    print("\nepisodes identical")


if __name__ == "__main__":
    main()
