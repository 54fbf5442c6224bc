"""The spec's ``analysis.responses``: each response's goal for the composite desirability.

    analysis:
      responses:
        - {name: success_rate, goal: maximize, lower: 50, upper: 100}
        - {name: collisions, goal: minimize, lower: 0, upper: 20, weight: 2, importance: 3}
        - {name: mean_time_to_goal, goal: target, lower: 10, target: 15, upper: 30}

Bounds are in the response's own units as results.csv holds it (success_rate in percent).
``weight`` shapes d between its bounds (1: linear; above 1: d stays low until the response is
near its best; below 1: rises fast), ``importance`` weighs d in the composite; both 0.1 to 10,
as in Minitab's Response Optimizer. The formulas are in ``doe.stats.desirability``.
"""

from __future__ import annotations

from typing import Literal, get_args

from pydantic import Field, model_validator

from navdoe.config import StrictModel

ResponseGoal = Literal["maximize", "minimize", "target"]
RESPONSE_GOALS: tuple[str, ...] = get_args(ResponseGoal)


class Response(StrictModel):
    """One response of a desirability: its results.csv column, goal, bounds and weights."""

    name: str = Field(description="a results.csv column, e.g. success_rate or spl")
    goal: ResponseGoal
    lower: float = Field(description="maximize: d = 0 below it; minimize: d = 1 below it; "
                         "target: d = 0 below it")
    upper: float = Field(description="maximize: d = 1 above it; minimize: d = 0 above it; "
                         "target: d = 0 above it")
    target: float | None = Field(None, description="goal target only: where d = 1")
    weight: float = Field(1.0, ge=0.1, le=10, description="shape of d between the bounds")
    importance: float = Field(1.0, ge=0.1, le=10, description="weight of d in the composite D")

    @model_validator(mode="after")
    def _ordered_bounds(self) -> Response:
        if not self.lower < self.upper:
            raise ValueError(f"lower below upper (got lower={self.lower:g}, "
                             f"upper={self.upper:g})")
        if (self.goal == "target") != (self.target is not None):
            raise ValueError("a target exactly with goal: target (got goal "
                             f"{self.goal} and target {self.target!r})")
        if self.target is not None and not self.lower < self.target < self.upper:
            raise ValueError(f"lower < target < upper (got {self.lower:g}, {self.target:g}, "
                             f"{self.upper:g})")
        return self
