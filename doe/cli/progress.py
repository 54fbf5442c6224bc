"""The progress bar every long `doe` command shows (one rich task per phase)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

if TYPE_CHECKING:  # torch is imported only when a command runs
    from agent.evaluate import ProgressFn


def progress_bar(console: Console) -> Progress:
    """A rich progress display: phase, bar, done/total, elapsed and remaining time."""
    return Progress(
        TextColumn("{task.description:>9}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=console,
    )


def rich_progress(progress: Progress) -> ProgressFn:
    """A :data:`ProgressFn` that drives one rich task per phase."""
    tasks: dict[str, Any] = {}

    def update(phase: str, done: int, total: int) -> None:
        if phase not in tasks:
            tasks[phase] = progress.add_task(phase, total=total)
        progress.update(tasks[phase], completed=done, total=total)

    return update
