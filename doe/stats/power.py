"""Power of a design before it is run: the smallest effect (or coefficient) it detects and the
replicates a target effect needs.

A coefficient b_j of a least-squares model with model matrix X has standard error
sigma sqrt(c_j), c_j the j-th diagonal element of (X'X)^-1, for a unit standard deviation
sigma. Its two-sided t test at ``alpha`` on the model's error df has power

    P(|T| > t(1 - alpha/2, df)),   T ~ noncentral t(df, b_j / (sigma sqrt(c_j)))

(scipy.stats.nct). A two-level design is the case X'X = N I (orthogonal +-1 columns over its
N factorial units; center points carry no contrast): an effect is 2 x coef, so c = 1 / N and
se(effect) = 2 sigma / sqrt(N). The error df are those of the design's model (every estimable
term up to ``max_order``, blocks and curvature, as ``doe analyze`` fits it); where that model
leaves none (an unreplicated design), the model of main effects and two-factor interactions
(else main effects) is used, the higher-order terms pooled into the error, and the result says
so. A response-surface design (``surface_power``) is tested on its second-order model (its
estimable terms and its blocks, as ``doe analyze --model quadratic`` fits it), one result per
term class (linear, interaction, square).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from doe.design.spec import StudySpec
from doe.design.terms import candidate_terms
from doe.stats.model import Frame
from doe.stats.quadratic import GROUPS, Region, quadratic_frame, quadratic_terms, term_group

POWER = 0.8


def coefficient_power(coef: float, sigma: float, c: float, df: float, alpha: float) -> float:
    """Power of the two-sided t test of a coefficient ``coef`` whose (X'X)^-1 diagonal element
    is ``c``, on ``df`` error df."""
    nc = coef / (sigma * np.sqrt(c))
    crit = stats.t.ppf(1 - alpha / 2, df)
    upper, lower = stats.nct.sf(crit, df, nc), stats.nct.cdf(-crit, df, nc)
    # far in the tails scipy's nct can return NaN where the probability is 1 (or 0)
    upper = upper if np.isfinite(upper) else float(nc > crit)
    return float(upper + (lower if np.isfinite(lower) else 0.0))


def detectable_coefficient(sigma: float, c: float, df: float, alpha: float,
                           power: float = POWER) -> float:
    """The smallest coefficient (of (X'X)^-1 diagonal element ``c``) detected with ``power``."""
    se = sigma * np.sqrt(c)
    high = se
    while coefficient_power(high, sigma, c, df, alpha) < power:
        high *= 2
    return float(optimize.brentq(lambda b: coefficient_power(b, sigma, c, df, alpha) - power,
                                 0.0, high, xtol=1e-10 * se))


def effect_power(effect: float, sigma: float, n: int, df: float, alpha: float) -> float:
    """Power of the two-sided t test of an effect from ``n`` factorial units on ``df`` df."""
    return coefficient_power(effect / 2, sigma, 1 / n, df, alpha)


def detectable_effect(sigma: float, n: int, df: float, alpha: float, power: float = POWER
                      ) -> float:
    """The smallest effect of a two-level design detected with ``power``."""
    return 2 * detectable_coefficient(sigma, 1 / n, df, alpha, power)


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


@dataclass(frozen=True)
class TermClassPower:
    """One term class of a second-order model: the smallest coefficient it detects."""

    group: str  # Linear, 2-Way Interaction or Square
    terms: int  # estimable terms of the class
    missing: int  # terms of the class the design cannot estimate
    coefficient: float  # detected with 80% power, response units per coded unit (its worst term)
    change: float  # the change that coefficient makes over the design region


@dataclass(frozen=True)
class SurfacePower:
    """What `doe plan` prints about power for a response-surface (or augmented) design."""

    sigma: float
    alpha: float
    runs: int
    parameters: int  # columns of the model matrix: constant, blocks and estimable terms
    df: int  # residual df of the second-order model
    region: Region
    classes: tuple[TermClassPower, ...]


def region_span(region: Region, group: str) -> float:
    """The range of a unit coefficient's term over the design region: x_i over [-r, r] (2r),
    x_i^2 from the center to the edge (r^2), x_i x_j over the cube (2) or the sphere (r^2)."""
    r = region.radius
    if group == GROUPS[0]:
        return 2 * r
    if group == GROUPS[1]:
        return r**2
    return 2 * r**2 if region.shape == "cube" else r**2


def surface_power(spec: StudySpec, sigma: float) -> SurfacePower:
    """Power of the planned design's second-order model for a unit standard deviation
    ``sigma``: per term class the smallest coefficient detected with 80% power (for the term of
    the class with the largest (X'X)^-1 diagonal element). NaN coefficients when the model
    leaves no residual df."""
    alpha, k = spec.analysis_settings.alpha, len(spec.factor_names)
    runs = spec.runs
    coded = runs[[f"{n}_coded" for n in spec.factor_names]].to_numpy(float)
    block = runs.block.to_numpy() if spec.blocked else None
    frame = quadratic_frame(coded, spec.factor_names, block)
    terms, dropped = frame.estimable(quadratic_terms(k))
    X, _ = frame.matrix(terms, curvature=False)
    df = len(coded) - X.shape[1]
    diagonal = np.diag(np.linalg.inv(X.T @ X))[X.shape[1] - len(terms):]
    region = Region.of(coded)
    classes = []
    for group in (GROUPS[0], GROUPS[2], GROUPS[1]):
        c = [d for t, d in zip(terms, diagonal) if term_group(t, k) == group]
        missing = sum(term_group(t, k) == group for t in dropped)
        coef = (detectable_coefficient(sigma, max(c), df, alpha) if c and df > 0
                else float("nan"))
        classes.append(TermClassPower(group, len(c), missing, coef,
                                      coef * region_span(region, group)))
    return SurfacePower(sigma, alpha, len(coded), X.shape[1], df, region, tuple(classes))
