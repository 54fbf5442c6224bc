"""The binomial GLM (logit link) of a study's success counts: maximum likelihood where it is
finite, Firth's penalised likelihood (doe.stats.firth) where the plain fit separates.

Agents that learn or collapse give design points at 0 % or 100 %: the maximum-likelihood
coefficients are then infinite ("separation"), and Firth's estimates (logistf's) are the finite,
bias-reduced answer. Both are quasi-binomial: the covariance is multiplied by the dispersion
max(1, Pearson chi2 / df) (1 without residual df), which the spread of trained agents around
their design point's mean makes large.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from doe.stats.firth import firth_logit

MAXIMUM_LIKELIHOOD = "maximum likelihood"
FIRTH = "Firth's penalised likelihood"
LEVEL = 0.95


@dataclass(frozen=True)
class BinomialGLM:
    """A fitted binomial GLM: coefficients with their (dispersion-scaled) covariance, Wald z, p
    and 95 % intervals (Wald for maximum likelihood; for Firth's fit, logistf's: p from the
    penalised likelihood ratio test, profile penalised likelihood intervals)."""

    method: str
    params: np.ndarray
    cov: np.ndarray
    p_values: np.ndarray
    ci_low: np.ndarray
    ci_high: np.ndarray
    df_resid: int
    deviance: float
    pearson_chi2: float
    dispersion: float

    @property
    def bse(self) -> np.ndarray:
        return np.sqrt(np.diag(self.cov))

    @property
    def z_values(self) -> np.ndarray:
        return self.params / self.bse


def _dispersion(pearson_chi2: float, df: int) -> float:
    return max(1.0, pearson_chi2 / df) if df > 0 else 1.0


def binomial_glm(successes: np.ndarray, trials: np.ndarray, X: np.ndarray) -> BinomialGLM | None:
    """The quasi-binomial GLM of ``successes`` out of ``trials`` on ``X``: by maximum likelihood,
    or by Firth's method where that separates (fitted rates within 1e-8 of 0 or 1, or no
    convergence); None when neither converges."""
    import statsmodels.api as sm
    from statsmodels.tools.sm_exceptions import PerfectSeparationWarning

    endog = np.column_stack([successes, trials - successes])
    with warnings.catch_warnings():
        # statsmodels also flags an exact fit of observed rates as "separation"; judge it here
        warnings.simplefilter("ignore", PerfectSeparationWarning)
        warnings.simplefilter("ignore", RuntimeWarning)
        res = sm.GLM(endog, X, family=sm.families.Binomial()).fit()
        mu = res.fittedvalues
        if res.converged and not np.any((mu < 1e-8) | (mu > 1 - 1e-8)):
            df = int(res.df_resid)
            dispersion = _dispersion(float(res.pearson_chi2), df)
            # an explicit scale: statsmodels 0.15's scale="X2" divides by the trials of a
            # two-column binomial endog and comes out m times too small
            if dispersion != 1.0:
                res = sm.GLM(endog, X, family=sm.families.Binomial()).fit(scale=dispersion)
            ci = np.asarray(res.conf_int(1 - LEVEL))
            return BinomialGLM(MAXIMUM_LIKELIHOOD, np.asarray(res.params),
                               np.asarray(res.cov_params()), np.asarray(res.pvalues), ci[:, 0],
                               ci[:, 1], df, float(res.deviance), float(res.pearson_chi2),
                               dispersion)
    firth = firth_logit(successes, trials, X)
    if not firth.converged:
        return None
    df = firth.df_resid
    dispersion = _dispersion(firth.pearson_chi2, df)
    firth = firth.with_scale(dispersion)
    columns = range(X.shape[1])
    intervals = np.array([firth.profile_interval(j, LEVEL) for j in columns]).reshape(-1, 2)
    p_values = np.array([firth.lr_test(j)[1] for j in columns])
    return BinomialGLM(FIRTH, firth.params, firth.cov, p_values, intervals[:, 0],
                       intervals[:, 1], df, firth.deviance, firth.pearson_chi2, dispersion)
