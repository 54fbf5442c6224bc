"""Where a report comes from: software versions, the git commit, the machine, the command line,
and the compute time of each phase of the study (from the jobs' state.json and train_log.csv).
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path

import pandas as pd

from agent.files import LOG_FILE
from doe.design.spec import StudySpec
from doe.run.folder import StudyFolder
from doe.run.runner import plan_jobs

PACKAGES = ("numpy", "scipy", "pandas", "statsmodels", "torch", "gymnasium", "pydoe",
            "matplotlib", "typer", "pydantic")


def version(package: str) -> str:
    """The installed version of ``package``, or 'not installed'."""
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return "not installed"


def _git(where: Path, *args: str) -> str | None:
    """The output of ``git -C where ARGS`` (None where it fails or there is no git)."""
    try:
        done = subprocess.run(["git", "-C", str(where), *args], capture_output=True, text=True,
                              timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() or None if done.returncode == 0 else None


def git_commit(where: Path) -> str | None:
    """``git describe --always --dirty`` of the repository holding ``where`` (None outside one,
    or without git)."""
    return _git(where, "describe", "--always", "--dirty", "--abbrev=12")


def checkout_commit(package: Path) -> str | None:
    """The commit of the git checkout whose top folder holds the package folder ``package``;
    None for an installed package (in site-packages, even where a virtual environment lies
    inside some other repository, whose commit says nothing about navdoe)."""
    top = _git(package, "rev-parse", "--show-toplevel")
    if top is None or Path(top).resolve() != package.resolve().parent:
        return None
    return git_commit(package)


def cpu_name() -> str:
    """The CPU's model name (from /proc/cpuinfo where there is one) and its logical cores."""
    name = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                name = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{name}, {os.cpu_count()} logical cores"


def command_line() -> str:
    """This process's command line (`doe ...` when it runs the doe CLI)."""
    program = Path(sys.argv[0]).name
    if program in ("__main__.py", "doe"):
        program = "doe"
    return " ".join([program, *sys.argv[1:]])


def software() -> list[str]:
    """Lines naming navdoe's version and commit, the date, the command line, Python, the
    packages and the CPU."""
    import navdoe

    commit = checkout_commit(Path(navdoe.__file__).resolve().parent)
    return [
        f"navdoe {version('navdoe')}" + (f", git commit `{commit}`" if commit else
                                         " (not from a git checkout)"),
        f"Report written {time.strftime('%Y-%m-%d %H:%M:%S %Z')} by `{command_line()}`",
        f"Python {platform.python_version()} ({platform.python_implementation()}) on "
        f"{platform.platform()}",
        "Packages: " + ", ".join(f"{p} {version(p)}" for p in PACKAGES),
        f"CPU: {cpu_name()}",
    ]


def compute_table(spec: StudySpec, folder: StudyFolder) -> pd.DataFrame:
    """Per phase (training, evaluation): the processes that ran it and their core-seconds (one
    core per process: a pack of agents trains in one single-threaded process).

    A pack's wall time is read from its jobs' state.json, its training time from the last
    ``wall_time`` of their train_log.csv (a ``trainer:`` function's job: all of it); evaluation
    is the rest. Jobs not done are left out.
    """
    packs: dict[tuple[str, ...], tuple[float, float]] = {}
    for p in plan_jobs(spec, folder):
        state = p.folder.state() or {}
        log = p.folder.path / LOG_FILE
        if state.get("state") != "done" or "wall_time" not in state:
            continue
        wall_time = float(state["wall_time"])
        if spec.trainer is None and not log.is_file():
            continue
        trained = (pd.read_csv(log, usecols=["wall_time"]).wall_time if spec.trainer is None
                   else pd.Series([wall_time]))
        pack = tuple(state.get("pack") or [p.folder.path.name])
        wall, train = packs.get(pack, (0.0, 0.0))
        packs[pack] = (max(wall, wall_time),
                       max(train, float(trained.iloc[-1]) if len(trained) else 0.0))
    train = sum(t for _, t in packs.values())
    wall = sum(w for w, _ in packs.values())
    return pd.DataFrame({"phase": ["training", "evaluation"], "processes": [len(packs)] * 2,
                         "core_seconds": [train, max(wall - train, 0.0)]})
