"""`doe status --watch` on a running study: the live table, its estimate of the time left, a
clean exit when the run ends or on Ctrl-C."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from doe_cli import run
from test_runner import _sigint_as_from_a_shell, doe_process, write_study

from doe.run.display import seconds_left
from doe.run.jobs import JobFolder, JobStatus, State
from doe.run.lock import lock_holder


def test_seconds_left_by_hand(tmp_path):
    def job(name: str, state: State, cost: tuple[float, float], progress=None):
        folder = JobFolder(tmp_path / name)
        folder.path.mkdir()
        if progress:
            folder.write_progress(*progress)
        return JobStatus(name, state, False, None, None, None), folder, cost

    rows = [job("done", State.DONE, (100, 10)),
            job("training", State.RUNNING, (100, 20), ("train", 25, 100)),  # 120 - 25 left
            job("pending", State.PENDING, (40, 10)),  # 50 left
            job("failed", State.FAILED, (100, 10)),
            job("evaluating", State.RUNNING, (100, 20), ("evaluate", 1, 2))]  # 120 - 110 left
    assert seconds_left(rows, workers=1) == pytest.approx(155)
    assert seconds_left(rows, workers=2) == pytest.approx(95)  # the longest job: 95 > 155 / 2


def watch(folder: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "doe.cli", "status", str(folder), "--watch",
                             "--interval", "0.2"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "COLUMNS": "200"},
                            preexec_fn=_sigint_as_from_a_shell)


def test_watch_shows_a_running_study_and_exits_when_it_ends_or_on_ctrl_c(tmp_path):
    study = write_study(tmp_path / "tiny.yaml", **{"base.train.total_steps": 16000})
    folder = tmp_path / "tiny"
    proc = doe_process("run", study, "--out", folder, "--jobs", "1", "--no-analyze")
    try:
        deadline = time.monotonic() + 120
        while not (lock_holder(folder) and list(folder.glob("jobs/*/progress.json"))):
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        code, out = run("status", folder)
        assert code == 0
        assert "`doe run` is running it" in out and "left by the estimate" in out
        assert "1 running, 3 pending" in out and "training " in out

        # both start while the run goes on: one to the end, one stopped by a Ctrl-C
        watcher, interrupted = watch(folder), watch(folder)
        for w in (watcher, interrupted):
            assert w.stdout.readline().startswith(f"Watching {folder} every 0.2 s")
        time.sleep(1)
        assert interrupted.poll() is None  # still watching
        interrupted.send_signal(signal.SIGINT)
        text = interrupted.communicate(timeout=30)[0]
        assert interrupted.returncode == 0, text
        assert "Traceback" not in text and "running" in text

        text = watcher.communicate(timeout=600)[0]
        assert watcher.returncode == 0, text
        assert proc.wait(timeout=60) == 0
        assert "4 jobs: 4 done" in text and "The `doe run` has ended." in text
    finally:
        if proc.poll() is None:
            proc.kill()
    code, out = run("status", folder, "--watch")
    assert code == 0 and "nothing to watch" in out
