"""`doe augment`: add a block of runs (center points, a fold-over, axial points) to a study.

The block is appended to the study's ``augment:`` list in its folder's study.yaml and to its
design.csv; `doe run DIR` then trains the new jobs only (the earlier ones keep their ids and
seeds) and analyses the whole study. A request the study cannot take changes nothing.
"""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

from navdoe.errors import InputError


def augment_command(
    study: Path = typer.Argument(..., help="A study folder, or a study YAML (its folder "
                                 "runs/<name>)."),
    with_: str = typer.Option(..., "--with", help="center | foldover | axial."),
    alpha: str | None = typer.Option(None, "--alpha", help="axial: rotatable (default) | "
                                     "orthogonal | face | a distance."),
    factors: str | None = typer.Option(None, "--factors", help="foldover: the factors whose "
                                       "signs flip; axial: the factors with axial points "
                                       "(default: all)."),
    center_points: int | None = typer.Option(None, "--center-points", help="Center runs of the "
                                             "block (center: default 4; others: 0)."),
) -> None:
    """Add a block of runs to a planned study and print the new design's properties."""
    from doe.cli.stats import names
    from doe.cli.surface import print_design
    from doe.design.augment import AUGMENT_KINDS, Augment, augment_portion, with_entry
    from doe.design.properties import describe
    from doe.design.spec import StudySpec
    from doe.design.surface import ALPHA_RULES
    from doe.run.folder import StudyFolder
    from doe.run.lock import study_lock

    spec, folder = StudyFolder.open(study)
    if not folder.study_file.is_file():
        raise InputError(folder.path, None, f"a planned study folder (run `doe plan {study}` "
                         "first)")
    if with_ not in AUGMENT_KINDS:
        raise InputError("--with", None, f"one of {', '.join(AUGMENT_KINDS)} (got {with_!r})")
    chosen = names(factors, "--factors")
    unknown = [f for f in chosen or [] if f not in spec.factors]
    if unknown:
        raise InputError("--factors", unknown[0], f"factors of study {spec.name} "
                         f"({', '.join(spec.factor_names)})")
    if center_points is not None and center_points < 0:
        raise InputError("--center-points", None, f"a whole number >= 0 (got {center_points})")
    distance: str | float | None = alpha
    if alpha is not None and alpha not in ALPHA_RULES:
        try:
            distance = float(alpha)
        except ValueError:
            distance = -1.0
        if not 0 < distance < float("inf"):
            raise InputError("--alpha", None, f"one of {', '.join(ALPHA_RULES)} or a positive "
                             f"distance (got {alpha!r})")
    entry = Augment.model_validate({"with": with_, "alpha": distance, "factors": chosen,
                                    "center_points": center_points})
    try:
        augment_portion(entry, spec.base_design, spec.runs)
    except ValueError as err:
        raise InputError(f"--with {with_}", None, str(err)) from None
    augmented = StudySpec.from_yaml(with_entry(spec.yaml_text(), entry), folder.study_file)
    with study_lock(folder.path):
        folder.write_plan(augmented)
    console = Console(emoji=False)
    added = augmented.trainings - spec.trainings
    console.print(f"[bold]Study {spec.name}[/]: {describe(augmented)}")
    console.print(f"Added block {int(augmented.runs.block.max())}: {added} trainings "
                  f"({spec.trainings} -> {augmented.trainings}); the {spec.trainings} planned "
                  "before keep their jobs", highlight=False)
    print_design(console, augmented)
    console.print(f"Wrote {folder.design_file} and {folder.study_file}; train the new block "
                  f"with `doe run {folder.path}`", highlight=False)


def register(app: typer.Typer) -> None:
    """Add `augment` to the `doe` app."""
    app.command("augment")(augment_command)
