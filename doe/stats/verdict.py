"""The verdict of a confirmation: the confirmation runs' mean response against the prediction.

The verdict compares with a row of ``analysis/prediction.csv`` (``doe.stats.prediction``): each
run's value (a built-in agent: its mean success rate over its evaluation repeats; a ``trainer:``
study: the response its function returned) against the prediction interval for one new run, the
mean of the N runs against the interval for a mean of N new runs. The confirmation holds when
the mean lies inside its interval; a mean outside is better or worse than predicted according to
the analysis goal. The mean comes with its own interval over the N confirmation seeds
(``mean_interval``, N >= 2): for a success rate the t interval on the logit scale, so it stays
inside 0-100 %, otherwise ``mean +- t(N - 1) s / sqrt(N)``. There is no verdict without a
prediction interval (no error degrees of freedom) or when the study's response was constant
(every run alike: the model predicts nothing a confirmation could test).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import statsmodels.api as sm
from scipy import stats

from doe.stats.dataset import DEFAULT_RESPONSE, is_rate
from doe.stats.prediction import DESIRABILITY, RECOMMENDED, Prediction
from navdoe.errors import InputError


def read_predictions(path: Path, response: str = DEFAULT_RESPONSE) -> dict[str, Prediction]:
    """The predictions of prediction.csv by point (InputError unless they predict ``response``,
    the study's response, which `doe confirm` measures)."""
    predictions = Prediction.read_all(path)
    predicted = next(iter(predictions.values())).response
    if predicted != response:
        raise InputError(path, "response", f"a prediction of {response}, which `doe confirm` "
                         f"measures (got {predicted!r}; run `doe analyze` on the study folder "
                         "without --response)")
    return predictions


def mean_interval(values: list[float] | tuple[float, ...], level: float, rate: bool
                  ) -> tuple[float, float]:
    """The ``level`` interval of the mean of ``values`` (NaN for fewer than 2).

    ``rate``: values are percentages (each a success rate over equal episode counts); the interval
    is that of the quasi-binomial GLM of the mean (logit link, Pearson dispersion, t on N - 1
    df), back-transformed, so it lies inside 0-100 % (equal values: the mean itself). Otherwise
    the t interval ``mean +- t(N - 1) s / sqrt(N)``.
    """
    y = np.asarray(values, float)
    n, mean = len(y), float(np.mean(y)) if len(y) else math.nan
    if n < 2:
        return math.nan, math.nan
    if np.ptp(y) == 0:
        return mean, mean
    if not rate:
        half = float(stats.t.ppf((1 + level) / 2, n - 1) * stats.sem(y))
        return mean - half, mean + half
    glm = sm.GLM(y / 100, np.ones((n, 1)), family=sm.families.Binomial())
    eta = np.asarray(glm.fit(scale="X2", use_t=True).conf_int(1 - level))[0]
    low, high = 100 / (1 + np.exp(-eta))
    return float(low), float(high)


@dataclass(frozen=True)
class Verdict:
    """The confirmation runs' values of the response against the prediction."""

    values: tuple[float, ...]
    predicted: float
    pi: tuple[float, float]
    interval: tuple[float, float]  # for the mean of len(values) runs
    level: float
    point: str = RECOMMENDED
    constant: bool = False
    goal: str = "maximize"
    response: str = DEFAULT_RESPONSE

    @property
    def mean(self) -> float:
        return float(np.mean(self.values))

    @property
    def spread(self) -> tuple[float, float]:
        """The interval of the mean over the runs (``mean_interval``; NaN for fewer than 2)."""
        return mean_interval(self.values, self.level, is_rate(self.response))

    @property
    def inside(self) -> list[bool]:
        """Per run: inside the one-run PI."""
        return [self.pi[0] <= v <= self.pi[1] for v in self.values]

    @property
    def holds(self) -> bool | None:
        """True when the mean lies inside its interval; None when it cannot be judged."""
        low, high = self.interval
        if self.constant or math.isnan(low) or math.isnan(high):
            return None
        return low <= self.mean <= high

    def message(self) -> str:
        """The verdict in plain words."""
        n, pct = len(self.values), f"{100 * self.level:g}%"
        rate = is_rate(self.response)
        what = "success rate" if self.response == DEFAULT_RESPONSE else self.response
        unit, noun = ("%", "agent") if rate else ("", "run")
        nouns = f"{noun}{'s' * (n > 1)}"
        at = {RECOMMENDED: "recommended settings",
              DESIRABILITY: "settings of the largest composite desirability"}.get(
            self.point, f"{self.point} design point")
        how = "logit t interval" if rate else "t interval"
        spread = "" if n < 2 else (f" ({pct} {how} over the {n} seeds "
                                   f"[{self.spread[0]:.4g}, {self.spread[1]:.4g}])")
        observed = (f"the mean {what} of the {n} confirmation {nouns} at the {at}, "
                    f"{self.mean:.4g}{unit}{spread},")
        if self.constant:
            return (f"The confirmation cannot be judged: {observed} is to be compared with a study "
                    f"whose response was {self.predicted:.4g}{unit} in every run, so the model "
                    "predicts nothing a confirmation could test (widen the factor ranges or "
                    "change the base settings).")
        if self.holds is None:
            return (f"The confirmation cannot be judged: {observed} is to be compared with a "
                    f"prediction of {self.predicted:.4g}{unit}, but the model has no error "
                    "degrees of freedom, so it gives no prediction interval.")
        low, high = self.interval
        within = f"the {pct} prediction interval for a mean of {n} {nouns}" if n > 1 else \
            f"the {pct} prediction interval for one {noun}"
        each = (f" {sum(self.inside)} of {n} {nouns} lie inside the {pct} prediction interval "
                f"for one {noun}, [{self.pi[0]:.4g}, {self.pi[1]:.4g}]." if n > 1 else "")
        if self.holds:
            return (f"The confirmation holds: {observed} lies inside {within}, "
                    f"[{low:.4g}, {high:.4g}] (predicted {self.predicted:.4g}{unit}).{each}")
        side = "below" if self.mean < low else "above"
        better = (side == "above") == (self.goal == "maximize")
        return (f"The confirmation does NOT hold: {observed} lies {side} {within}, "
                f"[{low:.4g}, {high:.4g}] (predicted {self.predicted:.4g}{unit}): the {nouns} do "
                f"{'better' if better else 'worse'} than the model predicts at the {at} "
                f"(goal: {self.goal}).{each}")


def judge(values: list[float], prediction: Prediction, goal: str = "maximize") -> Verdict:
    """The verdict on the confirmation runs' values of the predicted response."""
    return Verdict(tuple(float(v) for v in values), prediction.fit, prediction.pi,
                   prediction.mean_interval(len(values)), prediction.level, prediction.point,
                   prediction.constant, goal, prediction.response)


def verdict_of(table: pd.DataFrame, level: float, response: str = DEFAULT_RESPONSE
               ) -> list[Verdict]:
    """The verdicts a confirm.csv of ``response`` records, one per point it confirmed."""
    verdicts = []
    for point, rows in table.groupby("point", sort=False):
        agents, mean = rows[rows.row == "agent"], rows[rows.row == "mean"].iloc[0]
        first = agents.iloc[0]
        verdicts.append(Verdict(tuple(agents[response]), float(mean.predicted),
                                (float(first.low), float(first.high)),
                                (float(mean.low), float(mean.high)), level, str(point),
                                bool(mean.constant), str(mean.goal), response))
    return verdicts
