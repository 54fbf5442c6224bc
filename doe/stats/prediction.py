"""A model's prediction at a point, with intervals that stay on the response's scale.

Every interval is computed on the scale the model is linear in (the identity for OLS of the
response; the logit for the binomial GLM or the logit transform; arcsin(sqrt(p)) for the arcsine
transform) and mapped back:

    CI                    eta +- t(df) se
    interval for a mean   eta +- t(df) sqrt(se^2 + v / n)      (n new units; PI when n = 1)
    of n new units

``eta`` is the fitted value on that scale, ``se`` its standard error and ``v`` the variance of
one new unit there: the error mean square for OLS; for the quasi-binomial GLM the dispersion
phi times the binomial variance of one agent's rate, phi / (m mu (1 - mu)) on the logit scale
(delta method; m the episodes per agent). Back on the rate scale the limits lie inside 0-100 %.
For an untransformed OLS, this is exactly statsmodels' ``get_prediction`` CI and PI.

The quasi-binomial GLM's new agents (``new_unit`` ``beta``) are not normal on the logit scale:
near 0 or 100 % the delta method's v grows without bound (an agent at 99 % with phi = 85 and
m = 200 episodes: v = 61, so eta +- t sqrt(v) spans 0.002-100 %), while the model says one
agent's rate varies by phi mu (1 - mu) / m on the rate scale (6.6 points there). Their interval
is taken from the distribution with the model's two moments that stays in [0, 1], a beta (the
beta-binomial's, Williams 1982), mixed over mu = expit(eta + se T) with T Student's t on the
model's df (the CI's uncertainty), by Gauss-Legendre quadrature over T's quantiles. One agent:
a beta of mean mu and variance phi mu (1 - mu) / m, precision m / phi - 1. The mean of n agents:
the beta of its two moments, precision n m / phi - 1 (an approximation: within 0.5-2 points of
a simulation of n agents, the most near 100 %). No beta has a precision of 0 or less: the
interval is then 0-100 %.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy import optimize, special, stats

from doe.stats.dataset import read_csv
from navdoe.errors import InputError

RECOMMENDED, BEST_OBSERVED = "recommended", "best observed"
DESIRABILITY = "desirability"  # the settings of the largest composite desirability
QUADRATURE = 48  # Gauss-Legendre nodes over the fit's uncertainty (beta new units)


def back_transform(value: np.ndarray | float, how: str, percent: bool) -> np.ndarray | float:
    """Undo a transform (``none``, ``logit``, ``arcsine``) to the response's own scale."""
    if how == "none":
        return value
    p = 1 / (1 + np.exp(-value)) if how == "logit" else np.sin(np.clip(value, 0, np.pi / 2)) ** 2
    return 100 * p if percent else p


@dataclass(frozen=True)
class Prediction:
    """The prediction at one point (one row of analysis/prediction.csv)."""

    point: str  # RECOMMENDED, BEST_OBSERVED or DESIRABILITY
    response: str
    scale: str  # the scale the model is linear in, e.g. logit(success_rate)
    method: str  # how the intervals are computed, in words
    link: str  # the back-transform: none, logit or arcsine
    percent: bool
    fit_scale: float
    se_fit_scale: float
    unit_var_scale: float  # variance of one new unit on the model's scale
    df: float
    level: float
    constant: bool  # the response is the same in every run: nothing to predict
    terms: str
    new_unit: str = "normal"  # a new unit's law: normal on the model's scale, or beta (rates)

    def _back(self, value: float) -> float:
        return float(back_transform(value, self.link, self.percent)) + 0.0

    @property
    def fit(self) -> float:
        """The prediction on the response's scale."""
        return self._back(self.fit_scale)

    def _interval(self, var: float) -> tuple[float, float]:
        if self.constant or not self.df > 0 or math.isnan(var):
            return math.nan, math.nan
        half = stats.t.ppf((1 + self.level) / 2, self.df) * math.sqrt(var)
        return self._back(self.fit_scale - half), self._back(self.fit_scale + half)

    @property
    def ci(self) -> tuple[float, float]:
        """Confidence interval of the mean response at the point."""
        return self._interval(self.se_fit_scale**2)

    @property
    def pi(self) -> tuple[float, float]:
        """Prediction interval of one new unit (one agent) at the point."""
        return self.mean_interval(1)

    def mean_interval(self, n: int) -> tuple[float, float]:
        """The interval for the mean of ``n`` new units at the point."""
        if self.new_unit == "beta":
            return self._beta_interval(n)
        return self._interval(self.se_fit_scale**2 + self.unit_var_scale / n)

    def _beta_interval(self, n: int) -> tuple[float, float]:
        """The interval of the mean of ``n`` new agents' rates, a beta mixture (see above)."""
        if self.constant or not self.df > 0 or math.isnan(self.unit_var_scale):
            return math.nan, math.nan
        mu_fit = special.expit(self.fit_scale)
        spread = self.unit_var_scale * mu_fit * (1 - mu_fit)  # phi / m: var = spread mu (1 - mu)
        precision = n / spread - 1
        scale = 100.0 if self.percent else 1.0
        if not precision > 0:
            return 0.0, scale
        nodes, weights = np.polynomial.legendre.leggauss(QUADRATURE)
        mu = special.expit(self.fit_scale + self.se_fit_scale
                           * stats.t.ppf((nodes + 1) / 2, self.df))
        a, b, w = mu * precision, (1 - mu) * precision, weights / 2

        def quantile(q: float) -> float:
            cdf = lambda x: float(w @ stats.beta.cdf(x, a, b)) - q  # noqa: E731
            return scale * float(optimize.brentq(cdf, 0.0, 1.0, xtol=1e-12)) + 0.0

        tail = (1 - self.level) / 2
        return quantile(tail), quantile(1 - tail)

    def row(self) -> dict[str, object]:
        """This prediction as a row of prediction.csv (intervals on the response's scale)."""
        (ci_low, ci_high), (pi_low, pi_high) = self.ci, self.pi
        return {"point": self.point, "response": self.response, "scale": self.scale,
                "fit": self.fit, "ci_low": ci_low, "ci_high": ci_high, "pi_low": pi_low,
                "pi_high": pi_high, "method": self.method,
                **{k: v for k, v in asdict(self).items()
                   if k not in ("point", "response", "scale", "method")}}

    @classmethod
    def read_all(cls, path: Path) -> dict[str, Prediction]:
        """The predictions of a prediction.csv by point (InputError for another layout)."""
        table = read_csv(path)
        keys = ["point", *cls.__dataclass_fields__]
        missing = [k for k in keys if k not in table.columns]
        if missing:
            raise InputError(path, missing[0], "a prediction.csv as this version of `doe "
                             "analyze` writes it (run `doe analyze` again)")
        out = {}
        for row in table.to_dict("records"):
            fields = {k: row[k] for k in cls.__dataclass_fields__}
            fields["terms"] = str(fields["terms"])
            for k in ("percent", "constant"):
                fields[k] = bool(fields[k])
            out[str(row["point"])] = cls(**fields)
        return out
