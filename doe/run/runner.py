"""The study runner: every training of a study as a resumable job on a process pool.

    study = StudySpec.load("studies/smoke.yaml")
    report = run_study(study, StudyFolder.of(study), pool_spec("loky", jobs=2, scheduler=None))

Jobs are trained by the study's trainer (``doe.run.trainer``): the built-in DQN navigator, or
the spec's ``trainer:`` function.

``run_study`` plans the study (design.csv, study.yaml), takes the study's lock, and runs one job
per (design run, training seed) in ``<folder>/jobs/<job_id>/`` (see ``doe.run.jobs``): finished
jobs are reused, interrupted ones resume from their checkpoints, jobs whose resolved config
changed rerun from scratch, failed ones stay failed unless retried. When every job is done it
writes ``<folder>/results.csv``: the trainer's rows of every job, whose response columns every
job must have (a job that lacks one is marked failed, naming it).

Jobs are trained in packs (``run.pack`` agents per process, see ``job_packs``; with fewer packs
to run than workers the largest are split, ``spread_packs``); an agent's results do not depend on
its pack mates, so every way of running a study (workers, backend, interruptions) gives the same
results.csv.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import pandas as pd
from rich.console import Console
from rich.live import Live

from doe.design.spec import StudySpec
from doe.run.backends import PoolSpec, open_pool
from doe.run.display import StudyProgress, format_seconds
from doe.run.estimate import pack_seconds, packs_of, schedule_seconds, spread_packs
from doe.run.folder import StudyFolder
from doe.run.jobs import (
    Job,
    JobFolder,
    JobStatus,
    State,
    config_changes,
    config_hash,
    job_status,
    study_jobs,
)
from doe.run.lock import job_lock_if_free, study_lock
from doe.run.trainer import UNKNOWN_COST, Trainer, study_trainer
from doe.run.worker import Outcome, Task, pool_outcomes
from navdoe.errors import InputError


@dataclass(frozen=True)
class PlannedJob:
    """A job of the plan with its resolved config, the config's hash and its folder."""

    job: Job
    config: dict[str, Any]
    config_hash: str
    folder: JobFolder

    @property
    def job_id(self) -> str:
        return self.job.job_id

    def record(self) -> dict[str, Any]:
        """The content of the job's job.json."""
        j = self.job
        return {"job_id": j.job_id, "std_order": j.std_order, "run_order": j.run_order,
                "point": j.point, "replicate": j.replicate, "block": j.block,
                "center_point": j.center_point, "seed": j.seed, "levels": j.levels,
                "config_hash": self.config_hash, "config": self.config}


@dataclass(frozen=True)
class RunReport:
    """How a `doe run` ended: every job's status, the failures, and results.csv if written."""

    folder: StudyFolder
    statuses: dict[str, JobStatus]
    results: Path | None

    @property
    def failed(self) -> dict[str, str]:
        """Failed job ids and their errors."""
        return {i: s.error or "" for i, s in self.statuses.items() if s.state is State.FAILED}


def plan_jobs(spec: StudySpec, folder: StudyFolder, trainer: Trainer | None = None
              ) -> list[PlannedJob]:
    """The study's jobs in run order, each with its resolved config (by ``trainer``, default the
    study's) and folder."""
    trainer = trainer or study_trainer(spec, check=False)
    planned = []
    for job in study_jobs(spec):
        config = trainer.job_config(spec, job)
        planned.append(PlannedJob(job, config, config_hash(config), folder.job(job.job_id)))
    return planned


def job_packs(spec: StudySpec, planned: list[PlannedJob], trainer: Trainer | None = None
              ) -> list[list[PlannedJob]]:
    """Packs of up to ``run.pack`` jobs, consecutive in standard order among the jobs of the same
    ``trainer.pack_key`` (for DQN: their dqn, train and env settings, what ``train_many`` needs);
    in run order of their first job.
    """
    trainer = trainer or study_trainer(spec, check=False)
    return packs_of(planned, spec.run.pack, lambda p: trainer.pack_key(p.config),
                    lambda p: p.job.std_order, lambda p: p.job.run_order)


def todo_packs(spec: StudySpec, trainer: Trainer, planned: list[PlannedJob], todo: set[str],
               n_jobs: int) -> list[list[PlannedJob]]:
    """The packs of the ``todo`` jobs, split so that ``n_jobs`` workers (-1: a cluster's) each
    get one where there are fewer."""
    packs = [[p for p in pack if p.job_id in todo] for pack in job_packs(spec, planned, trainer)]
    return spread_packs([pack for pack in packs if pack], n_jobs)


def job_statuses(planned: list[PlannedJob], run_started: float | None) -> dict[str, JobStatus]:
    """Each planned job's status, read from its folder."""
    return {p.job_id: job_status(p.folder, p.config_hash, run_started) for p in planned}


def collect_results(spec: StudySpec, planned: list[PlannedJob], trainer: Trainer
                    ) -> tuple[pd.DataFrame, dict[str, str]]:
    """results.csv: the trainer's rows of every job (sorted by run order) after the job's columns;
    and the jobs that lack a response column another job has, with the error naming it."""
    extra = [c for c, used in (("block", spec.blocked),
                               ("center_point", spec.has_center_points)) if used]
    ordered = sorted(planned, key=lambda p: p.job.run_order)
    rows = {p.job_id: trainer.rows(p.folder) for p in ordered}
    first: dict[str, str] = {}  # response column -> the first job (in run order) that has it
    for job_id, job_rows in rows.items():
        for r in job_rows:
            first.update({k: job_id for k in r if k != trainer.key_column and k not in first})
    lacking = {}
    for job_id, job_rows in rows.items():
        missing = [k for k in first if any(k not in r for r in job_rows)]
        if missing:
            lacking[job_id] = (f"{spec.trainer or 'the trainer'} returned no {missing[0]!r}, "
                               f"which job {first[missing[0]]} returned")
    table = pd.DataFrame([{"std_order": p.job.std_order, "run_order": p.job.run_order,
                           **p.job.levels, "seed": p.job.seed, "block": p.job.block,
                           "center_point": int(p.job.center_point), **r}
                          for p in ordered for r in rows[p.job_id]])
    columns = ["std_order", "run_order", *spec.factor_names, "seed", trainer.key_column, *extra,
               *first]
    return (pd.DataFrame() if lacking else table[columns]), lacking


def run_study(spec: StudySpec, folder: StudyFolder, pool: PoolSpec, retry_failed: bool = False,
              console: Console | None = None, tensorboard: bool = False) -> RunReport:
    """Plan and run the unfinished jobs of ``spec`` in ``folder``; write results.csv once all are
    done. With ``tensorboard`` (or the spec's ``run.tensorboard``) the jobs trained keep
    TensorBoard runs in ``<folder>/tensorboard/`` (``doe.run.tensorboard``).

    Raises InputError if another `doe run` holds the study (or the pool cannot be reached);
    KeyboardInterrupt stops the pool, leaving every job resumable.
    """
    console = console or Console()
    _check_folder(spec, folder)
    trainer = study_trainer(spec, study_folder=folder.path, tensorboard=tensorboard)
    planned = plan_jobs(spec, folder, trainer)
    with open_pool(pool) as n_jobs, study_lock(folder.path, n_jobs) as started:
        folder.write_plan(spec)
        before = job_statuses(planned, None)
        todo = _announce(console, spec, trainer, planned, before, pool, n_jobs, retry_failed)
        if todo:
            folder.results_file.unlink(missing_ok=True)  # stale until every job is done again
            run_packs(console, spec, trainer, planned, todo, n_jobs, started)
        statuses = job_statuses(planned, None)
        if not all(s.state is State.DONE for s in statuses.values()):
            return RunReport(folder, statuses, None)
        for p in planned:  # a job finished before a kill -9 is never prepared again
            with job_lock_if_free(p.folder.path) as free:
                if free:
                    p.folder.remove_temporary_files()
        table, lacking = collect_results(spec, planned, trainer)
        if lacking:
            for p in planned:
                if p.job_id in lacking:
                    p.folder.write_failed(p.config_hash, lacking[p.job_id], lacking[p.job_id],
                                          [p.job_id])
            return RunReport(folder, job_statuses(planned, None), None)
        results = folder.write_results(table)
        console.print(f"Wrote {results} ({len(table)} rows)")
        return RunReport(folder, statuses, results)


def _check_folder(spec: StudySpec, folder: StudyFolder) -> None:
    """Refuse a folder that holds another study (its job folders would be overwritten)."""
    name = folder.study_name()
    if name is not None and name != spec.name:
        raise InputError(folder.study_file, "name", f"a folder of study {spec.name!r} (it holds "
                         f"study {name!r}); choose another --out")
    added = folder.augmented_blocks()
    if added > len(spec.augment):
        raise InputError(spec.source, "augment", f"the {added} block(s) `doe augment` added to "
                         f"{folder.path} (run the folder: `doe run {folder.path}`, which trains "
                         "them too)")


def _announce(console: Console, spec: StudySpec, trainer: Trainer, planned: list[PlannedJob],
              statuses: dict[str, JobStatus], pool: PoolSpec, n_jobs: int,
              retry_failed: bool) -> set[str]:
    """Print what this run will do (and why); return the ids of the jobs to run."""
    todo = set()
    reused, resumed, kept = [], [], []
    for p in planned:
        s = statuses[p.job_id]
        if s.state is State.DONE:
            reused.append(p.job_id)
        elif s.state is State.FAILED and not retry_failed:
            kept.append(p.job_id)
        else:
            todo.add(p.job_id)
            if s.changed:
                changes = config_changes((p.folder.job() or {}).get("config", {}), p.config)
                console.print(f"{p.job_id}: config changed ({', '.join(changes)}); rerunning it")
            elif s.checkpoint:
                resumed.append(f"{p.job_id} at step {s.checkpoint:,}")
    estimate = ""
    seconds = [[trainer.seconds(p.config) for p in pack]
               for pack in todo_packs(spec, trainer, planned, todo, n_jobs)]
    if n_jobs > 0 and all(s is not None for pack in seconds for s in pack):  # -1: a cluster
        known = [pack_seconds(cast(list[tuple[float, float]], pack), trainer.pack_share)
                 for pack in seconds]
        estimate = f", about {format_seconds(schedule_seconds(known, n_jobs))}"
    console.print(f"[bold]Study {spec.name}[/]: {len(planned)} jobs in packs of up to "
                  f"{spec.run.pack}; {len(todo)} to run on {pool.describe()}{estimate}",
                  highlight=False)
    if reused:
        console.print(f"Reusing {len(reused)} finished job(s)")
    jobs_dir = planned[0].folder.path.parent
    others = sorted({d.name for d in jobs_dir.glob("*") if d.is_dir()}
                    - {p.job_id for p in planned})
    if others:
        console.print(f"Ignoring {len(others)} job folder(s) the plan no longer has: "
                      f"{', '.join(others)}", highlight=False)
    if resumed:
        console.print(f"Resuming {', '.join(resumed)}")
    for job_id in kept:
        console.print(f"[red]{job_id} failed[/] earlier ({statuses[job_id].error}); "
                      "kept as failed (--retry-failed reruns it)", highlight=False)
    return todo


def run_packs(console: Console, spec: StudySpec, trainer: Trainer, planned: list[PlannedJob],
              todo: set[str], n_jobs: int, started: float) -> None:
    """Train the ``todo`` jobs of ``planned`` in packs on the open pool, showing progress."""
    packs = todo_packs(spec, trainer, planned, todo, n_jobs)
    display = StudyProgress({p.job_id: p.folder for p in planned if p.job_id in todo},
                            {p.job_id: trainer.seconds(p.config) or UNKNOWN_COST
                             for p in planned}, started)
    tasks = [[Task(p.record(), str(p.folder.path.resolve())) for p in pack] for pack in packs]
    with Live(display, console=console, refresh_per_second=2, transient=True):
        try:
            for outcome in pool_outcomes(tasks, trainer, n_jobs):
                display.finish(outcome.job_id)
                _print_outcome(console, outcome, planned)
        except KeyboardInterrupt:
            console.print("[yellow]Interrupted[/]: finished jobs are kept and the others resume "
                          "from their last checkpoint when you run the same command again.")
            raise


def _print_outcome(console: Console, outcome: Outcome, planned: list[PlannedJob]) -> None:
    if outcome.state is State.DONE:
        summary = f": {outcome.summary}" if outcome.summary else ""
        console.print(f"[green]done[/] {outcome.job_id}{summary} "
                      f"({format_seconds(outcome.wall_time)})", highlight=False)
    else:
        folder = next(p.folder.path for p in planned if p.job_id == outcome.job_id)
        console.print(f"[red]failed[/] {outcome.job_id}: {outcome.error} (see {folder}/error.txt)",
                      highlight=False)
