"""fcntl locks: one `doe run` per study folder, one process per job folder.

A lock lives as long as the process that holds it: a killed `doe run` (or worker) leaves no
stale lock behind. The study's lock file names its holder, so that a refused run can say who.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

from navdoe.errors import InputError

LOCK_FILE = ".lock"


def _try_lock(fh: IO[Any], mode: int, wait: float) -> bool:
    """Take the lock on ``fh``, retrying for ``wait`` seconds; True on success."""
    deadline = time.monotonic() + wait
    while True:
        try:
            fcntl.flock(fh, mode | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.05)


@contextmanager
def study_lock(folder: Path, workers: int | None = None) -> Iterator[float]:
    """Hold the study's lock (yielding the time it was taken), or refuse with an InputError.
    The lock file names the holder: pid, host, start time and its pool's ``workers``."""
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / LOCK_FILE, "a+", encoding="utf-8") as fh:
        # a brief wait lets a `doe status` that peeks at the lock finish
        if not _try_lock(fh, fcntl.LOCK_EX, wait=1.0):
            holder = lock_holder(folder) or {}
            since = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(holder.get("started", 0)))
            raise InputError(folder, None, "a study folder no other `doe run` is using (pid "
                             f"{holder.get('pid', '?')} on {holder.get('host', '?')} has run it "
                             f"since {since}; wait for it to end or stop it)")
        started = time.time()
        fh.seek(0)
        fh.truncate()
        fh.write(json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "started": started,
                             "workers": workers}))
        fh.flush()
        try:
            yield started
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def lock_holder(folder: Path) -> dict[str, Any] | None:
    """Who runs the study (pid, host, started, workers), or None when no `doe run` holds its
    lock."""
    path = folder / LOCK_FILE
    if not path.exists():
        return None
    with open(path, encoding="utf-8") as fh:
        if _try_lock(fh, fcntl.LOCK_SH, wait=0.0):
            fcntl.flock(fh, fcntl.LOCK_UN)
            return None
        try:
            return json.loads(fh.read() or "{}")
        except ValueError:
            return {}


@contextmanager
def job_lock(path: Path, on_wait: Callable[[], None]) -> Iterator[None]:
    """Hold the lock of one job folder; if another process holds it, call ``on_wait`` and wait.

    It keeps a worker left running by a killed `doe run` and the worker of the next run off
    the same job: the next one waits until the first has stopped.
    """
    path.mkdir(parents=True, exist_ok=True)
    with open(path / LOCK_FILE, "a", encoding="utf-8") as fh:
        if not _try_lock(fh, fcntl.LOCK_EX, wait=0.0):
            on_wait()
            fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


@contextmanager
def job_lock_if_free(path: Path) -> Iterator[bool]:
    """Hold the lock of an existing job folder if no other process holds it; yield whether it
    was taken (a worker of a killed `doe run` may still be finishing the job)."""
    with open(path / LOCK_FILE, "a", encoding="utf-8") as fh:
        taken = _try_lock(fh, fcntl.LOCK_EX, wait=0.0)
        try:
            yield taken
        finally:
            if taken:
                fcntl.flock(fh, fcntl.LOCK_UN)
