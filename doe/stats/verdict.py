"""The verdict of a confirmation: agents' mean success rates against the model's prediction.

The verdict compares with a row of ``analysis/prediction.csv`` (``doe.stats.prediction``): each
agent (its mean over its evaluation repeats) against the prediction interval for one new agent,
the mean of the N agents against the interval for a mean of N new agents. The confirmation
holds when the mean lies inside its interval. There is no verdict without an interval (no error
degrees of freedom) or when the study's response was constant (every run alike: the model
predicts nothing a confirmation could test).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from doe.stats.dataset import DEFAULT_RESPONSE
from doe.stats.prediction import RECOMMENDED, Prediction
from navdoe.errors import InputError


def read_predictions(path: Path) -> dict[str, Prediction]:
    """The predictions of prediction.csv by point (InputError unless they predict success_rate,
    which `doe confirm` measures)."""
    predictions = Prediction.read_all(path)
    response = next(iter(predictions.values())).response
    if response != DEFAULT_RESPONSE:
        raise InputError(path, "response", f"a prediction of {DEFAULT_RESPONSE}, which "
                         f"`doe confirm` measures (got {response!r}; run `doe analyze` "
                         "on the study folder without --response)")
    return predictions


@dataclass(frozen=True)
class Verdict:
    """Observed mean success rates (%) of the agents against the prediction."""

    rates: tuple[float, ...]
    predicted: float
    pi: tuple[float, float]
    interval: tuple[float, float]  # for the mean of len(rates) agents
    level: float
    point: str = RECOMMENDED
    constant: bool = False
    goal: str = "maximize"

    @property
    def mean(self) -> float:
        return float(np.mean(self.rates))

    @property
    def inside(self) -> list[bool]:
        """Per agent: inside the one-agent PI."""
        return [self.pi[0] <= r <= self.pi[1] for r in self.rates]

    @property
    def holds(self) -> bool | None:
        """True when the mean lies inside its interval; None when it cannot be judged."""
        low, high = self.interval
        if self.constant or math.isnan(low) or math.isnan(high):
            return None
        return low <= self.mean <= high

    def message(self) -> str:
        """The verdict in plain words."""
        n, pct = len(self.rates), f"{100 * self.level:g}%"
        at = "recommended settings" if self.point == RECOMMENDED else f"{self.point} design point"
        observed = (f"the mean success rate of the {n} confirmation agent{'s' * (n > 1)} at the "
                    f"{at}, {self.mean:.4g}%,")
        if self.constant:
            return (f"The confirmation cannot be judged: {observed} is to be compared with a study "
                    f"whose response was {self.predicted:.4g}% in every run, so the model predicts "
                    "nothing a confirmation could test (widen the factor ranges or change the "
                    "base settings).")
        if self.holds is None:
            return (f"The confirmation cannot be judged: {observed} is to be compared with a "
                    f"prediction of {self.predicted:.4g}%, but the model has no error degrees "
                    "of freedom, so it gives no prediction interval.")
        low, high = self.interval
        what = f"the {pct} prediction interval for a mean of {n} agents" if n > 1 else \
            f"the {pct} prediction interval for one agent"
        agents = (f" {sum(self.inside)} of {n} agents lie inside the {pct} prediction interval "
                  f"for one agent, [{self.pi[0]:.4g}, {self.pi[1]:.4g}]." if n > 1 else "")
        if self.holds:
            return (f"The confirmation holds: {observed} lies inside {what}, "
                    f"[{low:.4g}, {high:.4g}] (predicted {self.predicted:.4g}%).{agents}")
        side = "below" if self.mean < low else "above"
        better = (side == "above") == (self.goal == "maximize")
        return (f"The confirmation does NOT hold: {observed} lies {side} {what}, "
                f"[{low:.4g}, {high:.4g}] (predicted {self.predicted:.4g}%): the agents do "
                f"{'better' if better else 'worse'} than the model predicts at the {at} "
                f"(goal: {self.goal}).{agents}")


def judge(rates: list[float], prediction: Prediction, goal: str = "maximize") -> Verdict:
    """The verdict on the agents' mean success rates (%)."""
    return Verdict(tuple(float(r) for r in rates), prediction.fit, prediction.pi,
                   prediction.mean_interval(len(rates)), prediction.level, prediction.point,
                   prediction.constant, goal)


def verdict_of(table: pd.DataFrame, level: float) -> list[Verdict]:
    """The verdicts a confirm.csv records, one per point it confirmed."""
    verdicts = []
    for point, rows in table.groupby("point", sort=False):
        agents, mean = rows[rows.row == "agent"], rows[rows.row == "mean"].iloc[0]
        first = agents.iloc[0]
        verdicts.append(Verdict(tuple(agents.success_rate), float(mean.predicted),
                                (float(first.low), float(first.high)),
                                (float(mean.low), float(mean.high)), level, str(point),
                                bool(mean.constant), str(mean.goal)))
    return verdicts
