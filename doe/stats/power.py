"""Power of a two-level design before it is run: the smallest effect it detects and the
replicates a target effect needs.

An effect is estimated as 2 x coef from the N factorial units (center points carry no contrast),
so se(effect) = 2 sigma / sqrt(N) for a unit standard deviation sigma. Its two-sided t test at
``alpha`` on the error df of the model the analysis fits has power

    P(|T| > t(1 - alpha/2, df)),   T ~ noncentral t(df, delta sqrt(N) / (2 sigma))

(scipy.stats.nct). The error df are those of the design's model (every estimable term up to
``max_order``, blocks and curvature, as ``doe analyze`` fits it); where that model leaves none
(an unreplicated design), the model of main effects and two-factor interactions (else main
effects) is used, the higher-order terms pooled into the error, and the result says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from doe.design.spec import StudySpec
from doe.design.terms import candidate_terms
from doe.stats.model import Frame

POWER = 0.8


def effect_power(effect: float, sigma: float, n: int, df: float, alpha: float) -> float:
    """Power of the two-sided t test of an effect from ``n`` factorial units on ``df`` df."""
    nc = effect * np.sqrt(n) / (2 * sigma)
    crit = stats.t.ppf(1 - alpha / 2, df)
    upper, lower = stats.nct.sf(crit, df, nc), stats.nct.cdf(-crit, df, nc)
    # far in the tails scipy's nct can return NaN where the probability is 1 (or 0)
    upper = upper if np.isfinite(upper) else float(nc > crit)
    return float(upper + (lower if np.isfinite(lower) else 0.0))


def detectable_effect(sigma: float, n: int, df: float, alpha: float, power: float = POWER
                      ) -> float:
    """The smallest effect detected with ``power``."""
    se = 2 * sigma / np.sqrt(n)
    high = se
    while effect_power(high, sigma, n, df, alpha) < power:
        high *= 2
    return float(optimize.brentq(lambda d: effect_power(d, sigma, n, df, alpha) - power,
                                 0.0, high, xtol=1e-10 * se))


@dataclass(frozen=True)
class DesignPower:
    """What `doe plan` prints about power for one study and sigma."""

    sigma: float
    alpha: float
    replicates: int
    factorial_units: int
    df: int
    order: int  # the interaction order of the model whose error df are used
    full_order: int  # the order the analysis asks for
    effect: float  # the smallest effect detected with 80% power
    target: float | None = None
    replicates_for_target: int | None = None  # None: no target, or more than the search limit


def design_df(spec: StudySpec, replicates: int, max_order: int) -> tuple[int, int]:
    """(factorial units, error df) of the study's design in ``replicates`` replicates with every
    estimable term up to ``max_order``."""
    d = spec.design
    plan = spec.two_level_design.plan(replicates, d.center_points,
                                      blocks=d.blocks and replicates > 1).table
    coded = plan[[f"{n}_coded" for n in spec.factor_names]].to_numpy(float)
    block = plan.block.to_numpy() if d.blocks and replicates > 1 else None
    frame = Frame(coded, tuple(spec.factor_names), block)
    terms, _ = frame.estimable(candidate_terms(len(spec.factor_names), max_order))
    X, _ = frame.matrix(terms)
    return int((~frame.center).sum()), len(coded) - int(np.linalg.matrix_rank(X))


def design_power(spec: StudySpec, sigma: float, target: float | None = None,
                 max_replicates: int = 64) -> DesignPower:
    """Power of the planned design for a unit standard deviation ``sigma``."""
    a = spec.analysis_settings
    k = len(spec.factor_names)
    full = min(a.max_order or k, k)

    def model(r: int) -> tuple[int, int, int]:
        n, df = design_df(spec, r, full)
        if df > 0:
            return n, df, full
        for order in range(min(full - 1, 2), 0, -1):  # pool the 3-factor and higher terms
            n, df = design_df(spec, r, order)
            if df > 0:
                return n, df, order
        return n, 0, 1

    r = spec.design.replicates
    n, df, order = model(r)
    effect = detectable_effect(sigma, n, df, a.alpha) if df > 0 else float("nan")
    def enough(m: int) -> bool:
        n_m, df_m, _ = model(m)
        assert target is not None  # called only with a target
        return df_m > 0 and effect_power(target, sigma, n_m, df_m, a.alpha) >= POWER

    need = None
    if target is not None:
        need = next((m for m in range(1, max_replicates + 1) if enough(m)), None)
    return DesignPower(sigma, a.alpha, r, n, df, order, full, effect, target, need)
