"""The five partial rewards r1..r5 of Eqs. (2)-(7) in docs/reward.md, unweighted.

The total reward of a step is ``parts @ (a1, ..., a5) + collision_penalty * collision``
(:func:`total`); keeping the parts separate lets any weights be applied afterwards.
"""

from __future__ import annotations

import numpy as np

GOAL_REWARD = 100.0


def parts(
    goal_distance_prev: np.ndarray,
    goal_distance: np.ndarray,
    reached: np.ndarray,
    ranges_prev: np.ndarray,
    ranges: np.ndarray,
    detection_radius: float | np.ndarray,
    distance_scale: float | np.ndarray = 1.0,
) -> np.ndarray:
    """The partial rewards of one step for N worlds: (N, 5) float64, columns r1..r5.

    Args:
        goal_distance_prev, goal_distance: (N,) robot-goal distance d_{t-1}, d_t (m).
        reached: (N,) bool, the goal was reached this step (r2 = +100).
        ranges_prev, ranges: (N, B) LiDAR readings at t-1 and t (m, within the sensor's
            [range_min, range_max]).
        detection_radius: a beam detects an obstacle when its reading at t is below this (m);
            beams that detect nothing contribute 0 to r3 and r4. Scalar or (N,).
        distance_scale: multiplies every distance first (e.g. 100 for centimetres); scalar or
            (N,).

    r1 = 1 / d_t^2; r2 = +100 at the goal, else (d_{t-1} - d_t) / max(d_{t-1}, d_t);
    r3 = sum_i -1 / rho_i^2 and r4 = sum_i (rho_i - rho_prev_i) / rho_i over detecting beams i;
    r5 = -1.
    """
    s = np.asarray(distance_scale, dtype=np.float64)
    d_prev = np.asarray(goal_distance_prev, dtype=np.float64) * s
    d = np.asarray(goal_distance, dtype=np.float64) * s
    out = np.empty((d.shape[0], 5))
    np.divide(1.0, d * d, out=out[:, 0])
    out[:, 1] = np.where(reached, GOAL_REWARD, (d_prev - d) / np.maximum(d_prev, d))
    rho = np.asarray(ranges, dtype=np.float32).T  # (B, N)
    detects = rho < np.asarray(detection_radius, dtype=np.float32)
    inv = np.reciprocal(rho)
    inv *= detects
    # r4 is scale-free; r3 scales with 1/s^2
    out[:, 2] = _sum_beams(np.square(inv, dtype=np.float64)) * (-1.0 / (s * s))
    out[:, 3] = _sum_beams(
        np.multiply(rho - np.asarray(ranges_prev, dtype=np.float32).T, inv, dtype=np.float64)
    )
    out[:, 4] = -1.0
    return out


def total(
    reward_parts: np.ndarray,
    collision: np.ndarray,
    weights: np.ndarray | tuple[float, ...],
    collision_penalty: float | np.ndarray,
) -> np.ndarray:
    """Eq. (1) plus the collision penalty: ``parts @ (a1..a5) + collision_penalty * collision``.

    ``weights`` is (5,) or (N, 5) and ``collision_penalty`` scalar or (N,): one per world. Summed
    term by term (not by a BLAS product), so a world's reward does not depend on how many worlds
    are stepped with it.
    """
    w = np.broadcast_to(np.asarray(weights, dtype=np.float64), reward_parts.shape)
    out = np.asarray(collision_penalty, dtype=np.float64) * np.asarray(collision, dtype=np.float64)
    for i in range(reward_parts.shape[1]):
        out = out + w[:, i] * reward_parts[:, i]
    return out


def _sum_beams(a: np.ndarray) -> np.ndarray:
    """Sum (B, N) over beams in a fixed pairwise order, the same for any number of worlds N
    (``np.sum`` switches summation order with the memory layout)."""
    while len(a) > 1:
        half = len(a) // 2
        head = a[:half] + a[half : 2 * half]
        if len(a) % 2:
            head[0] += a[-1]
        a = head
    return a[0]
