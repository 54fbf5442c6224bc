"""`doe plan` and `doe analyze`: thin commands over doe.design and doe.stats.

The statistics stack (scipy, statsmodels, matplotlib) is imported inside the commands, so that
`doe --help` and the other commands start fast.
"""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

from navdoe.errors import InputError


def plan(
    study: Path = typer.Argument(..., help="Study spec (YAML)."),
    out: Path | None = typer.Option(None, "--out", help="Output folder (default: runs/<name>)."),
) -> None:
    """Build the study's design and write DIR/design.csv (and a copy of the spec, study.yaml)."""
    from doe.cli.summary import print_plan
    from doe.design.spec import StudySpec

    spec = StudySpec.load(study)
    design_csv = spec.write_plan(out or Path("runs") / spec.name)
    print_plan(Console(emoji=False), spec, design_csv)


def _names(value: str | None, flag: str) -> list[str] | None:
    if value is None:
        return None
    names = [n.strip() for n in value.split(",") if n.strip()]
    if not names or len(set(names)) != len(names):
        raise InputError(flag, None, f"comma-separated distinct column names (got {value!r})")
    return names


def analyze_command(
    source: Path = typer.Argument(..., help="STUDY.yaml, a study folder, or any CSV."),
    out: Path | None = typer.Option(None, "--out", help="Folder whose analysis/ gets the results "
                                    "(for STUDY.yaml: the run folder, default runs/<name>)."),
    factors: str | None = typer.Option(None, "--factors", help="Factor columns, e.g. A,B,C."),
    response: str | None = typer.Option(None, "--response", help="Response column "
                                        "(default: success_rate)."),
    replicates: str | None = typer.Option(None, "--replicates", help="Columns that repeat one "
                                          "response, e.g. rep1,rep2."),
    alpha: float | None = typer.Option(None, "--alpha", help="Significance level (default 0.05)."),
    max_order: int | None = typer.Option(None, "--max-order", help="Highest interaction order."),
    transform: str | None = typer.Option(None, "--transform", help="none | logit | arcsine."),
    reduce: bool | None = typer.Option(None, "--reduce/--no-reduce",
                                       help="Hierarchical backward elimination of inactive terms."),
) -> None:
    """Effects, ANOVA, Lenth, GLM, plots and recommended settings into DIR/analysis/."""
    from doe.cli.summary import print_analysis
    from doe.design.spec import TRANSFORMS, AnalysisSpec
    from doe.stats.analysis import analyze
    from doe.stats.dataset import analysis_input
    from doe.stats.plots import draw_plots, save_plots

    if alpha is not None and not 0 < alpha < 1:
        raise InputError("--alpha", None, f"a number between 0 and 1 (got {alpha})")
    if max_order is not None and max_order < 1:
        raise InputError("--max-order", None, f"a positive integer (got {max_order})")
    if transform is not None and transform not in TRANSFORMS:
        raise InputError("--transform", None, f"one of {', '.join(TRANSFORMS)} (got {transform!r})")
    data, spec, folder = analysis_input(source, _names(factors, "--factors"), response,
                                        _names(replicates, "--replicates"), run_folder=out)
    flags = {"alpha": alpha, "max_order": max_order, "transform": transform, "reduce": reduce}
    defaults = spec.analysis_settings if spec else AnalysisSpec()
    options = defaults.model_copy(update={k: v for k, v in flags.items() if v is not None})
    try:
        result = analyze(data, options)
    except ValueError as err:
        raise InputError(data.source, data.response, str(err)) from None
    figures = draw_plots(result)
    target = (out or folder) / "analysis"
    written = result.write(target) + save_plots(figures, target)
    print_analysis(Console(emoji=False), result, written)


def register(app: typer.Typer) -> None:
    """Add `plan` and `analyze` to the `doe` app."""
    app.command("plan")(plan)
    app.command("analyze")(analyze_command)
