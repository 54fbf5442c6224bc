"""Env-steps per second of the batched simulator against a per-world Python loop, on one core.

    .venv/bin/python bench/bench_env.py [--scenario train] [--seconds 2]

For N = 1, 16 and 1000 worlds of the scenario (random actions, so episodes end and autoreset
often), prints the env-steps/s of ``sim.BatchedNavEnv``, of :class:`LoopWorlds` (the same
step written the straightforward way: a Python loop over worlds, beams and shapes, with
``math``; it lives only here, as the baseline) and the ratio. Each figure is the best of five
timed rounds (the machine is shared). Before timing, both implementations take one step from
the same state and the largest observation difference is printed (they compute the same thing).

Then training's worlds (TrainConfig's env: random starts anywhere, about 1 in 5 clear) at
N = 256 (a pack of 8 x 32): with the rejection sampling's attempts drawn
``RESET_TRIES_AT_ONCE`` at a time against one at a time (the baseline, how resets drew before);
both give identical observations (checked).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

import sim  # noqa: E402
import sim.world  # noqa: E402
from agent.config import TrainConfig  # noqa: E402
from sim.obstacles import BOUNCE  # noqa: E402


class LoopWorlds:
    """N worlds stepped one after another in plain Python: the baseline of the benchmark.

    The same model as ``sim.Worlds`` (exact arc kinematics, obstacles as functions of time, exact
    ray casts against every arena wall, box edge and disc, the five reward parts, same-step
    reset to the scenario start with redrawn obstacles), without numpy in the step.
    """

    def __init__(self, env: sim.BatchedNavEnv) -> None:
        sc, cfg = env.scenario, env.config
        self.sc, self.cfg, self.rcfg = sc, cfg, env.reward_config
        self.table = [tuple(a) for a in env.action_table]
        self.rng = np.random.default_rng(0)
        geo = sc.geometry
        self.segments = [tuple(s) for s in geo.all_segments()]
        self.boxes = [tuple(b) for b in geo.boxes]
        mov = sc.moving
        self.obstacles = []
        for i in range(mov.count):
            if mov.kinds[i] == BOUNCE:
                self.obstacles.append(("bounce", float(mov.radii[i]), tuple(mov.region[i])))
            else:
                pts = [tuple(p) for p in mov.waypoints[i]]
                loop = pts + pts[:1]
                edges = [(a, b, math.dist(a, b)) for a, b in zip(loop[:-1], loop[1:], strict=True)]
                self.obstacles.append(("patrol", float(mov.radii[i]), edges))
        w = env.worlds  # start from the batched env's state
        self.x, self.y, self.th = list(w.x), list(w.y), list(w.theta)
        self.steps, self.path = list(w.steps), list(w.path_length)
        self.params = [
            [tuple(w.params[:, m, i]) for m in range(mov.count)] for i in range(env.num_envs)
        ]
        self.ranges = [list(map(float, w.ranges[i])) for i in range(env.num_envs)]
        self.dist = list(w.goal_distance)

    def obstacle_at(self, kind, radius, shape, p, t):
        if kind == "bounce":
            x0, y0, x1, y1 = shape
            out = []
            for lo, width, c, v in ((x0, x1 - x0, p[0], p[2]), (y0, y1 - y0, p[1], p[3])):
                u = math.fmod(c - lo + v * t, 2 * width)
                u = u + 2 * width if u < 0 else u
                out.append(lo + width - abs(u - width))
            return out
        s = math.fmod(p[0] + p[1] * t, sum(length for _, _, length in shape))
        for a, b, length in shape:
            if s < length:
                return [a[0] + (b[0] - a[0]) * s / length, a[1] + (b[1] - a[1]) * s / length]
            s -= length
        return list(shape[0][0])

    def scan(self, x, y, th, discs):
        n, rmax = self.cfg.lidar.n_beams, self.cfg.lidar.range_max
        out = []
        for k in range(n):
            a = th + 2 * math.pi * k / n
            dx, dy = math.cos(a), math.sin(a)
            best = rmax
            for x0, y0, x1, y1 in self.segments:
                ex, ey = x1 - x0, y1 - y0
                den = dx * ey - dy * ex
                if den == 0:
                    continue
                qx, qy = x0 - x, y0 - y
                t = (qx * ey - qy * ex) / den
                u = (qx * dy - qy * dx) / den
                if 0 <= u <= 1 and 0 <= t < best:
                    best = t
            for (cx, cy), r in discs:
                qx, qy = cx - x, cy - y
                b = qx * dx + qy * dy
                disc = b * b - (qx * qx + qy * qy - r * r)
                if b > 0 and disc >= 0 and b - math.sqrt(disc) < best:
                    best = b - math.sqrt(disc)
            out.append(min(max(best, self.cfg.lidar.range_min), rmax))
        return out

    def collides(self, x, y, discs):
        r = self.cfg.robot.radius
        xmin, ymin, xmax, ymax = self.sc.geometry.bounds
        if min(x - xmin, xmax - x, y - ymin, ymax - y) < r:
            return True
        for x0, y0, x1, y1 in self.boxes:
            gx, gy = max(x0 - x, 0, x - x1), max(y0 - y, 0, y - y1)
            if gx * gx + gy * gy < r * r:
                return True
        return any((cx - x) ** 2 + (cy - y) ** 2 < (r + rad) ** 2 for (cx, cy), rad in discs)

    def observe(self, i):
        cfg = self.cfg
        gx, gy = self.sc.goal[0] - self.x[i], self.sc.goal[1] - self.y[i]
        bearing = math.atan2(gy, gx) - self.th[i]
        return [r / cfg.lidar.range_max for r in self.ranges[i]] + [
            min(self.dist[i] / cfg.goal_distance_max, 1.0),
            math.sin(bearing),
            math.cos(bearing),
        ]

    def discs(self, i, t):
        return [
            (self.obstacle_at(kind, rad, shape, self.params[i][m], t), rad)
            for m, (kind, rad, shape) in enumerate(self.obstacles)
        ]

    def reset_world(self, i):
        sx, sy, sth = self.sc.start
        clear = self.cfg.robot.radius + self.cfg.start_clearance
        while True:
            params = self.sc.moving.draw(self.rng.random((4, self.sc.moving.count, 1)))[:, :, 0]
            self.params[i] = [tuple(params[:, m]) for m in range(params.shape[1])]
            if all(math.dist(c, (sx, sy)) >= clear + rad for c, rad in self.discs(i, 0.0)):
                break
        self.x[i], self.y[i], self.th[i], self.steps[i], self.path[i] = sx, sy, sth, 0, 0.0
        self.ranges[i] = self.scan(sx, sy, sth, self.discs(i, 0.0))
        self.dist[i] = math.hypot(self.sc.goal[0] - sx, self.sc.goal[1] - sy)

    def step(self, actions):
        cfg, dt, weights = self.cfg, self.cfg.dt, self.rcfg.weights()
        obs, rewards = [], []
        for i, a in enumerate(actions):
            v, w = self.table[a]
            th = self.th[i]
            if abs(w) > 1e-12:
                self.x[i] += v / w * (math.sin(th + w * dt) - math.sin(th))
                self.y[i] -= v / w * (math.cos(th + w * dt) - math.cos(th))
            else:
                self.x[i] += v * dt * math.cos(th)
                self.y[i] += v * dt * math.sin(th)
            self.th[i] = (th + w * dt + math.pi) % (2 * math.pi) - math.pi
            self.steps[i] += 1
            self.path[i] += abs(v) * dt
            discs = self.discs(i, self.steps[i] * dt)
            ranges = self.scan(self.x[i], self.y[i], self.th[i], discs)
            dist = math.hypot(self.sc.goal[0] - self.x[i], self.sc.goal[1] - self.y[i])
            collision = self.collides(self.x[i], self.y[i], discs)
            goal = dist < cfg.goal_radius and not collision
            d0 = self.dist[i]
            detect = (
                cfg.lidar.range_max
                if self.rcfg.detection_radius is None
                else self.rcfg.detection_radius
            )
            parts = [
                1 / dist**2,
                100.0 if goal else (d0 - dist) / max(d0, dist),
                -sum(1 / r**2 for r in ranges if r < detect),
                sum(
                    (r - r0) / r for r, r0 in zip(ranges, self.ranges[i], strict=True) if r < detect
                ),
                -1.0,
            ]
            rewards.append(
                sum(p * wt for p, wt in zip(parts, weights, strict=True))
                + self.rcfg.collision_penalty * collision
            )
            self.ranges[i], self.dist[i] = ranges, dist
            obs.append(self.observe(i))
            if collision or goal or self.steps[i] >= cfg.max_steps:
                self.reset_world(i)
        return obs, rewards


def rate(step, actions, n_worlds, seconds):
    """Best env-steps/s of five rounds, each about ``seconds`` / 5 long."""
    step(actions[0])
    t0 = time.perf_counter()
    step(actions[1])
    per_step = max(time.perf_counter() - t0, 1e-6)
    steps = max(1, min(len(actions) - 2, int(seconds / 5 / per_step)))
    best = 0.0
    for _ in range(5):
        start = time.perf_counter()
        for a in actions[2 : 2 + steps]:
            step(a)
        best = max(best, steps * n_worlds / (time.perf_counter() - start))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", default="train")
    parser.add_argument("--seconds", type=float, default=2.0, help="time budget per figure")
    args = parser.parse_args()

    check = sim.BatchedNavEnv(args.scenario, 64, seed=0)
    check.reset()
    loop = LoopWorlds(check)
    a = np.random.default_rng(0).integers(0, 5, 64)
    obs, *_, info = check.step(a)
    loop_obs, _ = loop.step(a)
    done = info["_final_obs"]
    diff = np.abs(np.array(loop_obs)[~done] - info["final_obs"][~done]).max()
    print(
        f"scenario {args.scenario}: one step from the same state, "
        f"max |obs(batched) - obs(loop)| = {diff:.1e}"
    )

    print(f"{'worlds':>7} {'batched steps/s':>16} {'loop steps/s':>13} {'ratio':>7}")
    for n in (1, 16, 1000):
        rng = np.random.default_rng(n)
        actions = [rng.integers(0, 5, n) for _ in range(4000)]
        env = sim.BatchedNavEnv(args.scenario, n, seed=n)
        env.reset()
        fast = rate(env.step, actions, n, args.seconds)
        slow = rate(LoopWorlds(env).step, actions, n, args.seconds)
        print(f"{n:>7} {fast:>16,.0f} {slow:>13,.0f} {fast / slow:>6.1f}x")
    resets(args.seconds)


def resets(seconds: float, n: int = 256) -> None:
    """Training worlds: attempts of the start rejection sampling drawn together vs one by one."""
    config = TrainConfig().env
    rng = np.random.default_rng(7)
    actions = [rng.integers(0, len(config.action_table()), n) for _ in range(4000)]
    together = sim.world.RESET_TRIES_AT_ONCE
    rates, obs = {}, {}
    for at_once in (1, together):
        sim.world.RESET_TRIES_AT_ONCE = at_once
        env = sim.BatchedNavEnv("train", n, config=config, seed=3)
        env.reset()
        obs[at_once] = [env.step(a)[0] for a in actions[:50]]
        rates[at_once] = rate(env.step, actions, n, seconds)
    sim.world.RESET_TRIES_AT_ONCE = together
    same = all(np.array_equal(a, b) for a, b in zip(obs[1], obs[together]))
    print(f"training worlds (random starts), N = {n}: start attempts one per pass "
          f"{rates[1]:,.0f} env steps/s, {together} per pass {rates[together]:,.0f}: "
          f"x{rates[together] / rates[1]:.2f}; identical observations: {same}")


if __name__ == "__main__":
    main()
