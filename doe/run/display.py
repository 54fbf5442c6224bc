"""What `doe run` and `doe status` show: the live progress of a study and its job table.

The live view reads the job folders' progress files on every refresh, so it works the same
whatever process (loky worker, Dask worker on another host) runs a job.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from rich.console import Group, RenderableType
from rich.progress import (
    BarColumn,
    Progress,
    TaskProgressColumn,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table

from doe.run.jobs import JobFolder, JobStatus, State

PHASES = {"train": "training", "evaluate": "evaluating", "waiting": "waiting for a previous run"}
STATE_ORDER = (State.DONE, State.RUNNING, State.PENDING, State.FAILED)


def format_seconds(seconds: float) -> str:
    """``42 s``, ``7 min 05 s`` or ``3 h 20 min``."""
    s = round(seconds)
    if s < 60:
        return f"{seconds:.1f} s" if seconds < 10 else f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


def seconds_done(cost: tuple[float, float], progress: Mapping[str, Any] | None) -> float:
    """The estimated seconds of a job's (training, evaluation) ``cost`` that its progress.json
    ``progress`` says are done."""
    if progress is None:
        return 0.0
    train_cost, eval_cost = cost
    share = progress["done"] / max(1, progress["total"])
    return {"train": train_cost * share,
            "evaluate": train_cost + eval_cost * share}.get(progress["phase"], 0.0)


def seconds_left(rows: Sequence[tuple[JobStatus, JobFolder, tuple[float, float]]],
                 workers: int) -> float:
    """The estimated seconds until the running and pending jobs of ``rows`` (status, folder,
    estimated cost) are done on ``workers`` workers: their work left shared among the workers,
    or the longest job's if that is longer."""
    left = [sum(cost) - seconds_done(cost, folder.progress() if s.state is State.RUNNING else None)
            for s, folder, cost in rows if s.state in (State.RUNNING, State.PENDING)]
    return max(sum(left) / max(1, workers), max(left, default=0.0))


class StudyProgress:
    """Overall progress of the jobs of this run (weighted by their estimated cost), the running
    jobs with their training success rate, and the time left. A rich renderable."""

    def __init__(self, folders: Mapping[str, JobFolder], costs: Mapping[str, tuple[float, float]],
                 started: float) -> None:
        self.folders = dict(folders)
        self.costs = {job_id: costs[job_id] for job_id in self.folders}
        self.started = started
        self.finished: set[str] = set()
        self.bar = Progress(TextColumn("{task.description}"), BarColumn(), TaskProgressColumn(),
                            TimeElapsedColumn(), TextColumn("left"), TimeRemainingColumn(),
                            speed_estimate_period=300)
        self.task = self.bar.add_task("", total=sum(map(sum, self.costs.values())))

    def finish(self, job_id: str) -> None:
        self.finished.add(job_id)

    def __rich__(self) -> RenderableType:
        completed = 0.0
        running = Table(box=None, pad_edge=False)
        for col in ("job", "phase", "progress", "train success"):
            running.add_column(col, justify="left" if col in ("job", "phase") else "right")
        for job_id, folder in self.folders.items():
            if job_id in self.finished:
                completed += sum(self.costs[job_id])
                continue
            p = folder.progress()
            if p is None or p.get("time", 0) < self.started:
                continue  # queued
            completed += seconds_done(self.costs[job_id], p)
            rate = folder.train_success_rate()
            running.add_row(job_id, PHASES.get(p["phase"], p["phase"]),
                            f"{p['done']:,}/{p['total']:,}", "" if rate is None else f"{rate:.1f}%")
        self.bar.update(self.task, completed=completed,
                        description=f"{len(self.finished)}/{len(self.folders)} jobs")
        return Group(self.bar, running) if running.row_count else self.bar


def job_progress(status: JobStatus, folder: JobFolder) -> str:
    """A running job's phase and steps: ``training 45,000/150,000``; empty for the others."""
    p = folder.progress() if status.state is State.RUNNING else None
    if p is None:
        return ""
    return f"{PHASES.get(p['phase'], p['phase'])} {p['done']:,}/{p['total']:,}"


def status_table(title: str, rows: Sequence[tuple[JobStatus, JobFolder, Mapping[str, float]]]
                 ) -> Table:
    """`doe status`: per job its factor levels, state (with a running job's progress),
    evaluation and training success, time."""
    table = Table(title=title, title_justify="left")
    levels = list(rows[0][2]) if rows else []
    for col in ("job", *levels, "state", "progress", "success %", "train success %", "time",
                "note"):
        table.add_column(col, justify="left" if col in ("job", "state", "progress", "note")
                         else "right")
    colors = {State.DONE: "green", State.FAILED: "red", State.RUNNING: "yellow",
              State.PENDING: "dim"}
    for status, folder, job_levels in rows:
        note = (status.error or "" if status.state is State.FAILED
                else "" if status.state is not State.PENDING
                else "config changed: reruns" if status.changed
                else f"resumes at step {status.checkpoint:,}" if status.checkpoint else "")
        done = status.state is State.DONE
        success = folder.eval_success_rate() if done else None
        train = None if status.changed else folder.train_success_rate()
        table.add_row(status.job_id, *(f"{v:g}" for v in job_levels.values()),
                      f"[{colors[status.state]}]{status.state.value}[/]",
                      job_progress(status, folder),
                      "" if success is None else f"{success:.1f}",
                      "" if train is None else f"{train:.1f}",
                      "" if status.wall_time is None else format_seconds(status.wall_time), note)
    return table
