"""`doe tune` and `doe compare`, and the desirability line of `doe analyze`: thin commands over
doe.run.tune, doe.run.compare and doe.stats.desirability."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pandas as pd
from rich.console import Console


def print_desirability(console: Console, written: Sequence[Path]) -> None:
    """The settings of the largest composite desirability and each response there, when the
    analysis wrote a desirability.csv."""
    from doe.run.study import DESIRABILITY_FILE

    path = next((p for p in written if p.name == DESIRABILITY_FILE), None)
    if path is None:
        return
    row = pd.read_csv(path).iloc[0]
    names = [c.removesuffix("_d") for c in row.index if c.endswith("_d")]
    factors = [c.removesuffix("_coded") for c in row.index if c.endswith("_coded")]
    settings = ", ".join(f"{f}={row[f]:.4g}" for f in factors)
    console.print(f"[bold]Composite desirability[/] D = {row.D:.3g} at {settings} ({path})",
                  highlight=False)
    for n in names:
        console.print(f"  {n}: {row[f'{n}_fit']:.4g} (95% CI {row[f'{n}_ci_low']:.4g} to "
                      f"{row[f'{n}_ci_high']:.4g}, PI {row[f'{n}_pi_low']:.4g} to "
                      f"{row[f'{n}_pi_high']:.4g}), d = {row[f'{n}_d']:.3g}", highlight=False)
