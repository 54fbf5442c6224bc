"""`doe run` and `doe status`: thin commands over doe.run.runner.

Exit status of `doe run`: 0 when every job is done (results.csv written, then analysed), 1 when
jobs failed (listed), 2 for bad input or a study another `doe run` holds, 130 on Ctrl-C.
"""

from __future__ import annotations

import time
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING

import typer
from rich.console import Console, Group, RenderableType
from rich.text import Text

from doe.cli.pool import BACKEND, JOBS, SCHEDULER

if TYPE_CHECKING:
    from doe.run.folder import StudyFolder
    from doe.run.runner import PlannedJob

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
    tensorboard: bool = typer.Option(False, "--tensorboard", help="Keep TensorBoard runs of the "
                                     "jobs trained in <folder>/tensorboard/ (as the spec's "
                                     "run.tensorboard; needs navdoe[tensorboard])."),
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
    report = run_study(spec, folder, pool, retry_failed=retry_failed, console=console,
                       tensorboard=tensorboard)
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
    watch: bool = typer.Option(False, "--watch", "-w", help="Refresh the table until the "
                               "`doe run` that runs the study ends (or Ctrl-C)."),
    interval: float = typer.Option(2.0, "--interval", min=0.1, help="Seconds between refreshes "
                                   "with --watch."),
) -> None:
    """Show every job of a study (pending / running / done / failed), its success rate and time;
    with --watch, live."""
    from functools import partial

    from rich.live import Live

    from doe.run.folder import StudyFolder
    from doe.run.lock import lock_holder
    from doe.run.runner import plan_jobs
    from doe.run.trainer import UNKNOWN_COST, study_trainer

    spec, folder = StudyFolder.open(source)
    trainer = study_trainer(spec, check=False)
    planned = plan_jobs(spec, folder, trainer)
    costs = {p.job_id: trainer.seconds(p.config) for p in planned}
    view = partial(_status_view, spec.name, folder, planned,
                   {k: v or UNKNOWN_COST for k, v in costs.items()},
                   all(v is not None for v in costs.values()))
    console = Console(emoji=False)
    if not watch or lock_holder(folder.path) is None:
        console.print(view())
        if watch:
            console.print("No `doe run` is running this study: nothing to watch.")
        return
    console.print(f"Watching {folder.path} every {interval:g} s: Ctrl-C stops watching (not the "
                  "run)", highlight=False)
    with Live(get_renderable=view, console=console, refresh_per_second=1 / interval,
              vertical_overflow="ellipsis"):
        try:
            while lock_holder(folder.path) is not None:
                time.sleep(interval)
        except KeyboardInterrupt:
            return
    console.print("The `doe run` has ended.")


def _status_view(name: str, folder: StudyFolder, planned: list[PlannedJob],
                 costs: dict[str, tuple[float, float]], estimated: bool) -> RenderableType:
    """The summary (jobs per state, time left by the estimate, who runs it) above the table."""
    from doe.run.display import STATE_ORDER, format_seconds, seconds_left, status_table
    from doe.run.lock import lock_holder
    from doe.run.runner import job_statuses

    holder = lock_holder(folder.path)
    statuses = job_statuses(planned, None if holder is None else holder.get("started", 0.0))
    counts = Counter(s.state for s in statuses.values())
    lines = [f"{len(planned)} jobs: " + ", ".join(f"{counts[k]} {k.value}" for k in STATE_ORDER)]
    if holder is not None:
        workers = holder.get("workers")
        left = ""
        if estimated and isinstance(workers, int) and workers > 0:
            seconds = seconds_left([(statuses[p.job_id], p.folder, costs[p.job_id])
                                    for p in planned], workers)
            left = f"; about {format_seconds(seconds)} left by the estimate"
        lines.append(f"`doe run` is running it: pid {holder.get('pid', '?')} on "
                     f"{holder.get('host', '?')}{left}")
    if folder.results_file.is_file():
        lines.append(f"Results: {folder.results_file}")
    rows = [(statuses[p.job_id], p.folder, p.job.levels) for p in planned]
    table = status_table(f"Study {name} ({folder.path}), jobs in run order", rows)
    return Group(Text("\n".join(lines)), table)


def register(app: typer.Typer) -> None:
    """Add `run` and `status` to the `doe` app."""
    app.command("run")(run_command)
    app.command("status")(status_command)
