"""Big worlds against the 5 x 3 m `test` room: env-steps/s, memory per world, an evaluation's time.

    .venv/bin/python bench/bench_worlds.py [--worlds 1000] [--rounds 5] [--evaluate RUN]

The worlds are made here, the same every time, and imported the way a user's are
(``sim.importing``):

- ``building``: a floor map of 27 x 51 m at 0.03 m (900 x 1700 cells): a corridor, rooms with
  doors and furniture, drawn as a map_server YAML + PGM (occupied 0, free 254);
- ``pillars``: a 4.5 x 14 m Gazebo world of 300 static cylinders (an SDF file);
- ``test``: the packaged room (3 boxes, 6 moving discs), the baseline.

Each world steps ``--worlds`` worlds in one ``sim.BatchedNavEnv`` with random actions and the
study's env config (random starts, autoreset), as bench/bench_env.py does. The rounds take the
worlds in turns; each figure is the best round, and the ratio to `test` is taken within a round
(the machine is shared). Memory: the bytes of every per-world array of ``sim.Worlds`` divided by
the number of worlds, beside the bytes of the static map (held once, shared by every world).

``--evaluate RUN`` (a `doe train` folder, e.g. a confirmation agent of the default study) adds the
evaluation protocol on the building: 1000 episodes over 20 drawn start-goal pairs under the map
planner and the shield (``nav.planner=map``, ``nav.shield=true``), on one core, timed.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import yaml  # noqa: E402
from PIL import Image  # noqa: E402

import sim  # noqa: E402
from sim.world import Worlds  # noqa: E402

RES = 0.03  # m, the building map's cells


def building_pixels(seed: int = 0, width: float = 27.0, height: float = 51.0) -> np.ndarray:
    """A floor plan as map_server pixels (rows from the top; 0 occupied, 254 free): outer walls,
    a 3 m corridor along y, rooms of 4-6.5 m either side with a 0.9 m door each, three pieces of
    furniture a room. Walls 0.15 m thick."""
    rng = np.random.default_rng(seed)
    h, w = int(round(height / RES)), int(round(width / RES))
    occ = np.zeros((h, w), bool)
    t = int(round(0.15 / RES))

    def cells(v: float) -> int:
        return int(v / RES)

    occ[:t], occ[-t:], occ[:, :t], occ[:, -t:] = True, True, True, True
    left, right = 11.5, 14.5
    for x in (left, right):
        occ[:, cells(x) : cells(x) + t] = True
    y = 0.0
    while y < height - 3:
        dy = rng.uniform(4.0, 6.5)
        for x0, x1, door_x in ((0.0, left, left), (right + 0.15, width, right)):
            wall = cells(min(y + dy, height - 0.2))
            occ[wall : wall + t, cells(x0) : cells(x1)] = True
            door = rng.uniform(y + 0.8, y + dy - 1.7)
            occ[cells(door) : cells(door + 0.9), cells(door_x) : cells(door_x) + t] = False
            for _ in range(3):
                bw, bh = rng.uniform(0.4, 1.4, 2)
                bx = rng.uniform(x0 + 0.6, x1 - bw - 0.6)
                by = rng.uniform(y + 0.6, y + dy - bh - 0.6)
                if by > y + 0.5:
                    occ[cells(by) : cells(by + bh), cells(bx) : cells(bx + bw)] = True
        y += dy
    return np.where(occ, 0, 254).astype(np.uint8)[::-1]


def pillars_sdf(count: int = 300, width: float = 4.5, height: float = 14.0, seed: int = 0) -> str:
    """An SDF world of ``count`` static cylinders (radius 4-10 cm, 10 cm apart at least) in a
    ``width`` x ``height`` field."""
    rng = np.random.default_rng(seed)
    placed: list[tuple[float, float, float]] = []
    while len(placed) < count:
        r = rng.uniform(0.04, 0.1)
        x, y = rng.uniform(r + 0.05, width - r - 0.05), rng.uniform(1.0 + r, height - 1.0 - r)
        if all(np.hypot(x - a, y - b) > r + c + 0.1 for a, b, c in placed):
            placed.append((x, y, r))
    models = "".join(
        f'<model name="pillar_{i}"><static>true</static><pose>{x:.4f} {y:.4f} 0.25 0 0 0</pose>'
        f'<link name="link"><collision name="c"><geometry><cylinder><radius>{r:.4f}</radius>'
        "<length>0.5</length></cylinder></geometry></collision></link></model>"
        for i, (x, y, r) in enumerate(placed)
    )
    corners = ('<model name="frame"><static>true</static><link name="link">'
               + "".join(f'<collision name="c{k}"><pose>{cx} {cy} 0.25 0 0 0</pose><geometry><box>'
                         f"<size>0.05 0.05 0.5</size></box></geometry></collision>"
                         for k, (cx, cy) in enumerate(((0, 0), (width, 0), (0, height),
                                                       (width, height))))
               + "</link></model>")  # fmt: skip
    return f'<sdf version="1.6"><world name="pillars">{corners}{models}</world></sdf>'


def make_worlds(folder: Path) -> dict[str, str]:
    """Write and import the building and the pillars into ``folder``; their scenario files."""
    from sim import importing

    Image.fromarray(building_pixels()).save(folder / "building.pgm")
    (folder / "building_map.yaml").write_text(yaml.safe_dump(
        {"image": "building.pgm", "resolution": RES, "origin": [0.0, 0.0, 0.0], "negate": 0,
         "occupied_thresh": 0.65, "free_thresh": 0.196}))  # fmt: skip
    (folder / "pillars.world").write_text(pillars_sdf())
    out = {}
    for name, world, start, goal in (
        ("building", importing.from_map(folder / "building_map.yaml"), (13.0, 1.0), (13.0, 12.0)),
        ("pillars", importing.from_world(folder / "pillars.world"), (2.25, 0.5), (2.25, 13.5)),
    ):
        data = importing.scenario_data(world, name, start, goal)
        importing.write_scenario(folder / f"{name}.yaml", data, world)
        out[name] = str(folder / f"{name}.yaml")
    return out


def per_world_bytes(worlds: Worlds) -> float:
    """Bytes of the arrays ``sim.Worlds`` keeps per world, divided by the number of worlds."""
    arrays = [getattr(worlds, k) for k in Worlds._STATE]
    arrays += [worlds.pair, worlds.goals, worlds._weights, worlds._penalty, worlds._scale,
               worlds._detect]  # fmt: skip
    return sum(a.nbytes for a in arrays) / worlds.num_envs


def static_bytes(scenario: sim.Scenario) -> int:
    """Bytes of the static map (geometry arrays and grid), held once for every world."""
    geo = scenario.geometry
    total = sum(a.nbytes for a in (geo.boxes, geo.segments, geo.circles))
    total += sum(p.nbytes for p in geo.polygons) + sum(w.nbytes for w in geo.walls)
    if geo.grid is not None:
        total += geo.grid.field.nbytes + geo.grid.occupied.nbytes
    return total + scenario.reach.labels.nbytes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--worlds", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--steps", type=int, default=40, help="timed steps per round")
    parser.add_argument("--evaluate", type=Path, help="a trained run to evaluate on the building")
    args = parser.parse_args()
    from agent.config import TrainConfig

    config = TrainConfig().env
    with tempfile.TemporaryDirectory() as tmp:
        files = {"test": "test", **make_worlds(Path(tmp))}
        envs = {}
        for name, file in files.items():
            start = time.perf_counter()
            envs[name] = sim.BatchedNavEnv(file, args.worlds, config=config, seed=1)
            envs[name].reset()
            print(f"{name}: loaded and reset in {time.perf_counter() - start:.1f} s")
        rng = np.random.default_rng(0)
        actions = [rng.integers(0, len(config.action_table()), args.worlds)
                   for _ in range(args.steps)]  # fmt: skip
        best = {name: 0.0 for name in envs}
        ratios: dict[str, list[float]] = {name: [] for name in envs}
        for _ in range(args.rounds):
            rates = {}
            for name, env in envs.items():
                start = time.perf_counter()
                for a in actions:
                    env.step(a)
                rates[name] = args.steps * args.worlds / (time.perf_counter() - start)
                best[name] = max(best[name], rates[name])
            for name in envs:
                ratios[name].append(rates[name] / rates["test"])
        print(f"\n{args.worlds} worlds, random actions, best of {args.rounds} rounds of "
              f"{args.steps} steps")
        print(f"{'world':>9} {'env-steps/s':>12} {'/ test (per round)':>22} {'per world':>10} "
              f"{'static map':>11}")
        for name, env in envs.items():
            r = ratios[name]
            print(f"{name:>9} {best[name]:>12,.0f} {min(r):>9.2f} - {max(r):.2f} "
                  f"{per_world_bytes(env.worlds):>8,.0f} B "
                  f"{static_bytes(env.worlds.scenario) / 1e6:>8.2f} MB")
        if args.evaluate:
            evaluate_building(args.evaluate, Path(tmp))


def evaluate_building(run: Path, folder: Path) -> None:
    """1000 episodes of the protocol on the building over 20 drawn pairs, map planner + shield."""
    import torch

    from agent.config import resolve_config
    from agent.evaluate import agent_policy, evaluate
    from agent.policy import load_policy
    from nav.pairs import draw_pairs
    from sim import importing

    torch.set_num_threads(1)
    world = importing.from_map(folder / "building_map.yaml")
    net, saved = load_policy(run)
    config = resolve_config(saved.model_dump(mode="json"), {
        "nav.planner": "map", "nav.shield": True, "eval.episodes": 1000, "eval.repeats": 1})
    pairs = draw_pairs(world.geometry, config.env.robot.radius, 20, 2.0, 13.2, seed=0)
    data = importing.scenario_data(world, "building_pairs", pairs=pairs)
    importing.write_scenario(folder / "building_pairs.yaml", data, world)
    start = time.perf_counter()
    res = evaluate(agent_policy(net, config), config, str(folder / "building_pairs.yaml"))
    seconds = time.perf_counter() - start
    print(f"\n{run}: 1000 episodes on the building (20 pairs, map + shield): {seconds:.1f} s, "
          f"{res.summary()}")


if __name__ == "__main__":
    main()
