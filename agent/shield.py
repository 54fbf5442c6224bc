"""A collision shield between a learned policy and the robot (what Nav2 calls a collision
monitor): of the discrete actions, the one the policy ranks highest among those whose arc, held
for ``horizon`` seconds, stays ``margin`` clear of every point of the current scan; the clearest
action where none does. DWA (agent/baselines.py) scores the same arcs.
"""

from __future__ import annotations

import numpy as np

from sim import kinematics
from sim.config import EnvConfig
from sim.lidar import beam_angles

SHIELD_MARGIN = 0.01  # m beyond the robot's radius an admissible arc keeps from every scan point


class ArcCheck:
    """Every action's arc in the robot frame (``samples`` points over ``horizon`` seconds) and
    its clearance from the scan points of an observation."""

    def __init__(self, config: EnvConfig, horizon: float, samples: int) -> None:
        self.config = config
        table = np.asarray(config.action_table(), dtype=np.float64)
        times = horizon * np.arange(1, samples + 1) / samples
        inc = [kinematics.increments(table, t) for t in times]
        self.arc_x = np.stack([i.chord * np.cos(i.half_turn) for i in inc], 1)  # (A, K)
        self.arc_y = np.stack([i.chord * np.sin(i.half_turn) for i in inc], 1)
        self.end_theta = inc[-1].turn
        self.beams = beam_angles(config.lidar.n_beams)

    def clearance(self, obs: np.ndarray) -> np.ndarray:
        """(N, A): the least distance (m) from each action's arc to a scan point, less the
        robot's radius (beams that return nothing are no points)."""
        cfg = self.config
        ranges = obs[:, : cfg.lidar.n_beams].astype(np.float64) * cfg.lidar.range_max
        hit = ranges < cfg.lidar.range_max * 0.999
        px = np.where(hit, ranges * np.cos(self.beams), 1e3)[:, None, None, :]
        py = np.where(hit, ranges * np.sin(self.beams), 1e3)[:, None, None, :]
        dist = np.hypot(self.arc_x[None, :, :, None] - px, self.arc_y[None, :, :, None] - py)
        return dist.min(-1).min(-1) - cfg.robot.radius


def best_admissible(scores: np.ndarray, clearance: np.ndarray, margin: float) -> np.ndarray:
    """Actions (N,): the highest of ``scores`` (N, A) among the actions whose ``clearance``
    (N, A) exceeds ``margin``, or the clearest action where none does."""
    admissible = clearance > margin
    best = np.where(admissible, scores, -np.inf).argmax(-1)
    stuck = ~admissible.any(-1)
    best[stuck] = clearance[stuck].argmax(-1)
    return best


class Shield:
    """Masks the actions whose arc comes within :data:`SHIELD_MARGIN` of the scan."""

    def __init__(self, config: EnvConfig, horizon: float, samples: int = 4) -> None:
        self.arcs = ArcCheck(config, horizon, samples)

    def choose(self, scores: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """Actions (N,): the policy's best admissible action for each row of ``scores``."""
        return best_admissible(scores, self.arcs.clearance(obs), SHIELD_MARGIN)
