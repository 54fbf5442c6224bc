"""`doe run` and `doe status`: thin commands over doe.run.runner.

Exit status of `doe run`: 0 when every job is done (results.csv written, then analysed), 1 when
jobs failed (listed), 2 for bad input or a study another `doe run` holds, 130 on Ctrl-C.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import typer
from rich.console import Console

from doe.cli.pool import BACKEND, JOBS, SCHEDULER

STUDY_HELP = "STUDY.yaml (its folder runs/<name>) or a study folder."


def run_command(
    study: Path = typer.Argument(..., help="Study spec (YAML), or a study folder (its "
                                 "study.yaml)."),
    out: Path | None = typer.Option(None, "--out", help="Study folder (default: runs/<name>)."),
    jobs: int | None = JOBS,
    backend: str = BACKEND,
    scheduler: str | None = SCHEDULER,
    retry_failed: bool = typer.Option(False, "--retry-failed", help="Run failed jobs again."),
    analyze: bool = typer.Option(True, "--analyze/--no-analyze", help="Analyse results.csv at "
                                 "the end (as `doe analyze DIR`)."),
) -> None:
    """Plan the study, train and evaluate every job (resumable), write results.csv, analyse it."""
    from doe.cli.optimize import print_desirability
    from doe.cli.summary import print_analysis
    from doe.design.spec import StudySpec
    from doe.run.backends import pool_spec
    from doe.run.folder import StudyFolder
    from doe.run.runner import run_study
    from doe.run.study import analyze_study

    if study.is_dir() and out is None:  # a study folder: its study.yaml (augmented or not)
        spec, folder = StudyFolder.open(study)
    else:
        spec = StudySpec.load(study)
        folder = StudyFolder.of(spec, out)
    pool = pool_spec(backend, jobs, scheduler)
    console = Console(emoji=False)
    report = run_study(spec, folder, pool, retry_failed=retry_failed, console=console)
    if report.results is None:
        failed = report.failed
        for job_id, error in failed.items():
            console.print(f"[red]failed[/] {job_id}: {error}", highlight=False)
        console.print(f"{len(failed)} of {len(report.statuses)} jobs failed (tracebacks in "
                      f"{folder.path}/jobs/<job>/error.txt); results.csv needs every job: fix the "
                      "cause and rerun with --retry-failed", highlight=False)
        raise typer.Exit(1)
    if analyze:
        result, written = analyze_study(spec, folder)
        print_analysis(console, result, written)
        print_desirability(console, written)


def status_command(
    source: Path = typer.Argument(..., help=STUDY_HELP),
) -> None:
    """Show every job of a study (pending / running / done / failed), its success rate and time."""
    from doe.run.display import status_table
    from doe.run.folder import StudyFolder
    from doe.run.lock import lock_holder
    from doe.run.runner import study_statuses

    spec, folder = StudyFolder.open(source)
    planned, statuses = study_statuses(spec, folder)
    console = Console(emoji=False)
    rows = [(statuses[p.job_id], p.folder, p.job.levels) for p in planned]
    console.print(status_table(f"Study {spec.name} ({folder.path}), jobs in run order", rows))
    counts = Counter(s.state.value for s in statuses.values())
    console.print(f"{len(planned)} jobs: " + ", ".join(
        f"{counts[k]} {k}" for k in ("done", "running", "pending", "failed")), highlight=False)
    holder = lock_holder(folder.path)
    if holder is not None:
        console.print(f"`doe run` is running it: pid {holder.get('pid', '?')} on "
                      f"{holder.get('host', '?')}", highlight=False)
    if folder.results_file.is_file():
        console.print(f"Results: {folder.results_file}", highlight=False)


def register(app: typer.Typer) -> None:
    """Add `run` and `status` to the `doe` app."""
    app.command("run")(run_command)
    app.command("status")(status_command)
