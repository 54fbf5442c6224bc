"""Composite desirability of several responses (Derringer and Suich 1980, as Minitab's Response
Optimizer) and the settings that maximize it over the design region.

Each response y gets an individual desirability d in [0, 1] from its goal, its bounds L < U
(target T between them) and its weight w (``doe.design.responses.Response``):

    maximize   d = 0 below L,   ((y - L) / (U - L))^w from L to U,   1 above U
    minimize   d = 1 below L,   ((U - y) / (U - L))^w from L to U,   0 above U
    target     ((y - L) / (T - L))^w from L to T,   ((U - y) / (U - T))^w from T to U,
               0 outside [L, U]

and the composite D = (prod d_i^r_i)^(1 / sum r_i), r_i the importances. ``optimize`` maximizes
D of the responses' predicted means over the coded box [-1, 1]^k: every corner of the factors
the models depend on (the others stay at mid-range), then L-BFGS-B from the best corners, the
center and Halton points. It works with any fitted model that predicts, with intervals, at a
coded point (a ``Predictor``).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import optimize as sp_optimize
from scipy.stats import qmc

from doe.design.responses import Response
from doe.stats.prediction import Prediction

Predictor = Callable[[np.ndarray], Prediction]  # a fitted model's prediction at a coded point
MAX_CORNERS = 12  # corners are enumerated for at most this many factors (4096 points)
STARTS = 4  # local searches start from the best corners and the center, plus this many Halton


def individual(y: np.ndarray | float, response: Response) -> np.ndarray:
    """The individual desirability d of response values ``y``."""
    y = np.asarray(y, float)
    low, high, w = response.lower, response.upper, response.weight
    if response.goal == "maximize":
        return np.clip((y - low) / (high - low), 0, 1) ** w
    if response.goal == "minimize":
        return np.clip((high - y) / (high - low), 0, 1) ** w
    assert response.target is not None  # a target goal has one (Response validates it)
    t = float(response.target)
    rising = np.clip((y - low) / (t - low), 0, 1) ** w
    falling = np.clip((high - y) / (high - t), 0, 1) ** w
    return np.where(y <= t, rising, falling)


def composite(d: np.ndarray, importance: Sequence[float]) -> np.ndarray:
    """D = (prod d_i^r_i)^(1 / sum r_i) of individual desirabilities ``d`` (last axis: the
    responses)."""
    r = np.asarray(importance, float)
    return np.prod(np.asarray(d, float) ** r, axis=-1) ** (1 / r.sum())


@dataclass(frozen=True)
class Optimum:
    """The settings that maximize D, with each response's prediction and d there."""

    coded: np.ndarray
    predictions: list[Prediction]
    d: np.ndarray
    D: float


def optimize(predictors: Sequence[Predictor], responses: Sequence[Response], k: int,
             active: Sequence[int] | None = None) -> Optimum:
    """The coded point of the box [-1, 1]^k with the largest composite desirability of the
    predicted means; ``active``: the factors the models depend on (default all)."""
    active = list(range(k)) if active is None else sorted(active)
    importance = [r.importance for r in responses]

    def at(x: np.ndarray) -> np.ndarray:
        point = np.zeros(k)
        point[active] = x
        return point

    def value(x: np.ndarray) -> float:
        fits = [p(at(x)).fit for p in predictors]
        d = np.array([individual(f, r) for f, r in zip(fits, responses)])
        return float(composite(d, importance))

    m = len(active)
    corners = (np.array(list(itertools.product((-1.0, 1.0), repeat=m)), float).reshape(-1, m)
               if 0 < m <= MAX_CORNERS else np.zeros((1 if m == 0 else 0, m)))  # m = 0: centre
    candidates, scores = list(corners), [value(c) for c in corners]
    if m:
        best_corners = corners[np.argsort(-np.array(scores), kind="stable")[:3]]
        halton = qmc.scale(qmc.Halton(m, scramble=False).random(STARTS + 1)[1:], -1, 1)
        for start in [*best_corners, np.zeros(m), *halton]:
            res = sp_optimize.minimize(
                lambda x: -value(x), start, method="L-BFGS-B", bounds=[(-1.0, 1.0)] * m)
            candidates.append(np.clip(res.x, -1, 1))
            scores.append(value(candidates[-1]))
    best = at(candidates[int(np.argmax(np.array(scores) >= max(scores) - 1e-9))])
    predictions = [p(best) for p in predictors]
    d = np.array([float(individual(p.fit, r)) for p, r in zip(predictions, responses)])
    return Optimum(best, predictions, d, float(composite(d, importance)))


def optimum_table(optimum: Optimum, responses: Sequence[Response], factors: Sequence[str],
                  actual: Callable[[int, float], float]) -> pd.DataFrame:
    """desirability.csv: one row of the settings (actual and coded), each response's
    prediction with its intervals and d, and D."""
    row: dict[str, object] = {}
    row.update({f: actual(j, c) for j, (f, c) in enumerate(zip(factors, optimum.coded))})
    row.update({f"{f}_coded": float(c) for f, c in zip(factors, optimum.coded)})
    for r, p, d in zip(responses, optimum.predictions, optimum.d):
        (ci_low, ci_high), (pi_low, pi_high) = p.ci, p.pi
        row.update({f"{r.name}_fit": p.fit, f"{r.name}_ci_low": ci_low,
                    f"{r.name}_ci_high": ci_high, f"{r.name}_pi_low": pi_low,
                    f"{r.name}_pi_high": pi_high, f"{r.name}_d": d})
    row["D"] = optimum.D
    return pd.DataFrame([row])
