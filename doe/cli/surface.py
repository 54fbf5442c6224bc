"""What `doe plan`, `doe augment` and `doe analyze` print for response-surface designs and
augmented studies: the blocks and the design's properties, and the second-order analysis."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from doe.cli.heading import print_heading
from doe.design.augment import combined_cube
from doe.design.properties import block_counts, design_properties
from doe.design.spec import StudySpec
from doe.stats.power import SurfacePower
from doe.stats.quadratic import SurfaceAnalysis


def _num(x: float, digits: int = 4) -> str:
    return "*" if x is None or np.isnan(x) else f"{x:.{digits}g}"


def block_table(spec: StudySpec) -> Table:
    """Per block: its factorial, axial, edge (Box-Behnken) and center runs of one replicate."""
    table = Table(title=f"Blocks (runs per replicate; {spec.design.replicates} replicate(s))",
                  title_justify="left")
    counts = block_counts(spec)
    for col in counts.columns:
        table.add_column(str(col), justify="right")
    for row in counts.itertuples(index=False):
        table.add_row(*(str(v) for v in row))
    return table


def print_design(console: Console, spec: StudySpec) -> None:
    """The blocks and properties of a response-surface design or an augmented study."""
    console.print(block_table(spec))
    for line in design_properties(spec):
        console.print(line, highlight=False)
    if spec.base_design is not None and spec.augment:
        cube = combined_cube(spec.base_design, spec.runs)
        if cube.kind == "fractional" and cube.defining_relation:
            aliases = Table(title="Alias structure of the factorial points (up to 3-factor "
                            "interactions)", title_justify="left")
            aliases.add_column("effect")
            aliases.add_column("aliased with")
            row: Any  # itertuples rows: their columns' types are known only at run time
            for row in cube.alias_table(3).itertuples(index=False):
                aliases.add_row(row.effect, row.aliases or "-")
            console.print(aliases)


def print_surface_power(console: Console, p: SurfacePower, source: str) -> None:
    """Per term class of the second-order model, the smallest coefficient detected with 80%
    power and the change it makes over the design region (or why there is none)."""
    console.print(f"Power of the second-order model (sigma {p.sigma:.4g} from {escape(source)}; "
                  f"{p.runs} runs, {p.parameters} parameters, {p.df} residual df, alpha "
                  f"{p.alpha:g}):", highlight=False)
    if p.df == 0:
        console.print("  no residual degrees of freedom: the model is saturated, so its terms "
                      "cannot be tested; add center points or replicates", highlight=False)
        return
    table = Table(title=f"Smallest coefficient detected with 80% power (response units per "
                  f"coded unit; the change is over {p.region.describe()})", title_justify="left")
    for col in ("terms", "estimable", "coefficient", "change over the region"):
        table.add_column(col, justify="right" if col != "terms" else "left")
    for c in p.classes:
        estimable = f"{c.terms}" + (f" ({c.missing} not)" if c.missing else "")
        table.add_row(c.group, estimable, _num(c.coefficient), _num(c.change))
    console.print(table)


def print_surface_analysis(console: Console, a: SurfaceAnalysis, written: Sequence[Path]) -> None:
    """The second-order model, its ANOVA groups, the stationary point, the canonical analysis
    and the recommendation."""
    print_heading(console, "Second-order analysis", a)
    table = Table(title="Coded coefficients", title_justify="left")
    for col in ("term", "coef", "se coef", "t", "p"):
        table.add_column(col, justify="right" if col != "term" else "left")
    row: Any  # itertuples rows: their columns' types are known only at run time
    for row in a.fit.coefficients().itertuples(index=False):
        cells = [escape(row.term), _num(row.coef), _num(row.se_coef), _num(row.t_value, 3),
                 _num(row.p_value, 3)]
        active = row.p_value < a.options.alpha and row.term != "Constant"
        table.add_row(*(f"[bold]{c}[/]" if active else c for c in cells))
    console.print(table)
    anova = Table(title="Analysis of variance", title_justify="left")
    for col in ("source", "df", "adj SS", "adj MS", "F", "p"):
        anova.add_column(col, justify="right" if col != "source" else "left")
    for row in a.fit.anova().itertuples(index=False):
        anova.add_row(escape(row.source), str(row.df), _num(row.adj_ss), _num(row.adj_ms),
                      _num(row.f_value, 3), _num(row.p_value, 3))
    console.print(anova)
    s = a.fit.summary()
    console.print(f"S = {_num(s['s'])}   R-sq = {_num(100 * s['r_sq'], 4)}%   "
                  f"R-sq(adj) = {_num(100 * s['r_sq_adj'], 4)}%   R-sq(pred) = "
                  f"{_num(100 * s['r_sq_pred'], 4)}%   (error df {a.fit.df_resid})")
    if a.eigenvalues is not None:
        console.print("Canonical analysis: eigenvalues of B " + ", ".join(
            f"{v:.4g}" for v in a.eigenvalues) + f": the stationary point is a [bold]{a.kind}[/]")
    points = a.stationary_table()
    rec = Table(title=f"Stationary point and optimum on the design region "
                f"({a.region.describe()}; goal {a.options.goal})", title_justify="left")
    for col in ("point", "factor", "coded", "actual", "predicted", "95% CI", "95% PI"):
        rec.add_column(col)
    for row in points.itertuples(index=False):
        rec.add_row(row.point + ("" if row.inside_region else " (outside)"), escape(row.factor),
                    f"{row.coded:+.4g}", f"{row.actual:.5g}", _num(row.fit),
                    f"[{_num(row.ci_low)}, {_num(row.ci_high)}]",
                    f"[{_num(row.pi_low)}, {_num(row.pi_high)}]")
    console.print(rec)
    if written:
        console.print(f"Wrote {len(written)} files to {written[0].parent}")
