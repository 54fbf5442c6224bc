"""What `doe plan`, `doe augment` and `doe analyze` print for response-surface designs and
augmented studies: the blocks and the design's properties, and the second-order analysis."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from doe.design.augment import combined_cube, main_effects_clear
from doe.design.factorial import roman
from doe.design.spec import StudySpec
from doe.design.surface import blocks_orthogonal, rotatable, second_order_columns
from doe.stats.quadratic import SurfaceAnalysis, supports_quadratic


def _num(x: float, digits: int = 4) -> str:
    return "*" if x is None or np.isnan(x) else f"{x:.{digits}g}"


def describe(spec: StudySpec) -> str:
    """A one-line name of the study's design and the blocks added to it."""
    d, k = spec.design, len(spec.factors)
    if d.type == "box-behnken":
        name = f"Box-Behnken design, {k} factors, {d.center_points} center run(s)"
    elif d.type == "ccd":
        name = (f"central composite design: {spec.two_level_design.describe()} cube, {2 * k} "
                f"axial points (alpha {d.alpha or 'rotatable'}), "
                f"{d.center_points + d.axial_center_points} center run(s)")
    else:
        name = spec.two_level_design.describe()
    added = [e.kind + (f" ({', '.join(e.factors)})" if e.factors else "")
             + (f" alpha {e.alpha}" if e.alpha is not None else "") for e in spec.augment]
    return name + (f"; augmented with {', then '.join(added)}" if added else "")


def block_table(spec: StudySpec) -> Table:
    """Per block: its factorial, axial, edge (Box-Behnken) and center runs of one replicate."""
    runs = spec.runs
    coded = runs[[f"{n}_coded" for n in spec.factor_names]].to_numpy(float)
    one = runs.replicate.to_numpy() == 1
    table = Table(title=f"Blocks (runs per replicate; {spec.design.replicates} replicate(s))",
                  title_justify="left")
    for col in ("block", "factorial", "axial", "edge", "center"):
        table.add_column(col, justify="right")
    nonzero = (coded != 0).sum(axis=1)
    factorial = np.all(np.abs(coded) == 1, axis=1)
    for block in dict.fromkeys(runs.block):
        rows = one & (runs.block.to_numpy() == block)
        counts = [factorial & rows, (nonzero == 1) & ~factorial & rows,
                  (nonzero > 1) & ~factorial & rows, (nonzero == 0) & rows]
        table.add_row(str(block), *(str(int(c.sum())) for c in counts))
    return table


def design_properties(spec: StudySpec) -> list[str]:
    """The design's properties in words: its factorial part (resolution and defining relation
    after fold-overs), the axial distance, rotatability, orthogonal blocking and whether the
    second-order model is estimable."""
    runs = spec.runs
    coded = runs[[f"{n}_coded" for n in spec.factor_names]].to_numpy(float)
    one = coded[runs.replicate.to_numpy() == 1]
    lines = []
    if spec.base_design is not None:
        cube = combined_cube(spec.base_design, runs)
        lines.append(f"Factorial points: {cube.describe()}")
        if cube.kind == "fractional" and cube.defining_relation:
            lines.append(f"Defining relation: {cube.relation_text()} (resolution "
                         f"{roman(cube.resolution)})")
        elif cube.kind == "plackett_burman":
            clear = main_effects_clear(cube.matrix)
            lines.append("Main effects are " + ("clear of" if clear else "partially aliased "
                         "with") + " two-factor interactions")
    axial = (np.count_nonzero(one, axis=1) == 1) & ~np.all(np.abs(one) == 1, axis=1)
    if axial.any():
        alpha = float(np.abs(one[axial]).max())
        lines.append(f"Axial distance alpha = {alpha:.6g} (coded)")
    if supports_quadratic(one):
        lines.append(f"Rotatable: {'yes' if rotatable(one) else 'no'}")
        model = np.column_stack([np.ones(len(coded)), second_order_columns(coded)])
        full = np.linalg.matrix_rank(model) == model.shape[1]
        lines.append("Full second-order model estimable: " + ("yes" if full else "no"))
    center = np.all(coded == 0, axis=1)
    by_block = pd.Series(center).groupby(runs.block.to_numpy()).all()
    if center.any() and by_block[runs.block.to_numpy()[center]].all():
        lines.append("Curvature is confounded with the block(s) of center runs alone: put "
                     "center runs into a block with other points (--center-points) to test it")
    if runs.block.nunique() > 1:
        orthogonal = blocks_orthogonal(coded, runs.block.to_numpy())
        lines.append(f"Blocks orthogonal to the second-order model: "
                     f"{'yes' if orthogonal else 'no'}")
    return lines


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


def print_surface_analysis(console: Console, a: SurfaceAnalysis, written: Sequence[Path]) -> None:
    """The second-order model, its ANOVA groups, the stationary point, the canonical analysis
    and the recommendation."""
    from doe.cli.summary import print_heading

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
