"""The verdict of a confirmation: agents' mean success rates against the model's prediction.

The verdict compares with ``analysis/prediction.csv``. Its prediction interval (PI) is for one
new unit, i.e. one agent's mean over its evaluation repeats: each agent is checked against it.
The mean of the N agents is checked against the interval for a mean of N new units,
fit +- t sqrt(se^2 + s^2 / N), whose half-width follows from those of the CI (t se) and the PI
(t sqrt(se^2 + s^2)): h_N^2 = h_CI^2 + (h_PI^2 - h_CI^2) / N. That is exact for an untransformed
analysis; on a transformed scale the mean is checked against the one-agent PI (wider). The
confirmation holds when the mean lies inside its interval; without error degrees of freedom
there is no interval and no verdict.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from doe.stats.dataset import DEFAULT_RESPONSE, read_csv
from navdoe.errors import InputError

PREDICTION_KEYS = ("response", "scale", "fit", "ci_low", "ci_high", "pi_low", "pi_high", "level")


@dataclass(frozen=True)
class Prediction:
    """The model's prediction at the recommended settings (one row of prediction.csv)."""

    fit: float
    ci: tuple[float, float]
    pi: tuple[float, float]
    level: float
    transformed: bool

    @classmethod
    def read(cls, path: Path) -> Prediction:
        """Read prediction.csv (InputError unless it predicts success_rate)."""
        table = read_csv(path)
        missing = [k for k in PREDICTION_KEYS if k not in table.columns]
        if missing:
            raise InputError(path, missing[0], "a prediction.csv as `doe analyze` writes it "
                             f"(columns {', '.join(PREDICTION_KEYS)})")
        row = table.iloc[0]
        if row.response != DEFAULT_RESPONSE:
            raise InputError(path, "response", f"a prediction of {DEFAULT_RESPONSE}, which "
                             f"`doe confirm` measures (got {row.response!r}; run `doe analyze` "
                             "on the study folder without --response)")
        return cls(float(row.fit), (float(row.ci_low), float(row.ci_high)),
                   (float(row.pi_low), float(row.pi_high)), float(row.level),
                   row.scale != row.response)

    def mean_interval(self, n: int) -> tuple[float, float]:
        """The interval for the mean of ``n`` new agents (the PI when ``n`` is 1 or the
        analysis is transformed)."""
        if self.transformed or n == 1:
            return self.pi
        h_ci, h_pi = (self.ci[1] - self.ci[0]) / 2, (self.pi[1] - self.pi[0]) / 2
        half = math.sqrt(h_ci**2 + (h_pi**2 - h_ci**2) / n)
        return self.fit - half, self.fit + half


@dataclass(frozen=True)
class Verdict:
    """Observed mean success rates (%) of the agents against the prediction."""

    rates: tuple[float, ...]
    predicted: float
    pi: tuple[float, float]
    interval: tuple[float, float]  # for the mean of len(rates) agents
    level: float

    @property
    def mean(self) -> float:
        return float(np.mean(self.rates))

    @property
    def inside(self) -> list[bool]:
        """Per agent: inside the one-agent PI."""
        return [self.pi[0] <= r <= self.pi[1] for r in self.rates]

    @property
    def holds(self) -> bool | None:
        """True when the mean lies inside its interval; None when there is no interval."""
        low, high = self.interval
        if math.isnan(low) or math.isnan(high):
            return None
        return low <= self.mean <= high

    def message(self) -> str:
        """The verdict in plain words."""
        n, pct = len(self.rates), f"{100 * self.level:g}%"
        observed = (f"the mean success rate of the {n} confirmation agent{'s' * (n > 1)} at the "
                    f"recommended settings, {self.mean:.4g}%,")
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
        return (f"The confirmation does NOT hold: {observed} lies {side} {what}, "
                f"[{low:.4g}, {high:.4g}] (predicted {self.predicted:.4g}%), so the model's "
                f"prediction at the recommended settings is not confirmed.{agents}")


def judge(rates: list[float], prediction: Prediction) -> Verdict:
    """The verdict on the agents' mean success rates (%)."""
    return Verdict(tuple(float(r) for r in rates), prediction.fit, prediction.pi,
                   prediction.mean_interval(len(rates)), prediction.level)


def verdict_of(table: pd.DataFrame, level: float) -> Verdict:
    """The verdict a confirm.csv records."""
    agents, mean = table[table.row == "agent"], table[table.row == "mean"].iloc[0]
    first = agents.iloc[0]
    return Verdict(tuple(agents.success_rate), float(mean.predicted),
                   (float(first.low), float(first.high)), (float(mean.low), float(mean.high)),
                   level)
