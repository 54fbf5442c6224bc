"""Helpers for tests of the `doe` CLI: run it in this process the way doe.cli.main would
(InputError -> exit status 2), and a tiny study that trains in seconds."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
import yaml
from typer.testing import CliRunner

from doe.cli import app
from navdoe.errors import InputError

if TYPE_CHECKING:
    from doe.design.spec import StudySpec
    from doe.run.folder import StudyFolder
    from doe.run.jobs import Job


def run(*args: object) -> tuple[int, str]:
    """Exit status and output of `doe ARGS...` (wide terminal, so messages are not wrapped)."""
    result = CliRunner().invoke(app, [str(a) for a in args], env={"COLUMNS": "200"})
    if isinstance(result.exception, InputError):
        return 2, str(result.exception)
    if result.exception and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result.exit_code, result.output


# A 2^(3-1) study that trains 4 agents in seconds.
TINY: dict[str, Any] = {
    "name": "tiny",
    "seed": 3,  # its agents' success rates differ (all 0% would leave nothing to analyse)
    "factors": {"a2": {"low": 1, "high": 20, "path": "reward.a2"},
                "a3": {"low": 0.01, "high": 0.5, "path": "reward.a3"},
                "a5": {"low": 0.1, "high": 2, "path": "reward.a5"}},
    "design": {"type": "fractional", "generators": ["C = AB"]},
    "base": {"dqn": {"learning_starts": 200, "buffer_size": 2000, "batch_size": 32,
                     "hidden": [16, 16]},
             "train": {"total_steps": 1000, "num_envs": 8, "checkpoint_every": 500,
                       "log_every": 250},
             "eval": {"episodes": 10, "repeats": 2}},
}


# agent mean success rates (%) of the tiny study in 2 replicates, by (point, replicate); each
# agent's two evaluation repeats are its mean - 1 and its mean + 1
RATES = {(1, 1): 20, (1, 2): 24, (2, 1): 70, (2, 2): 62, (3, 1): 30, (3, 2): 36, (4, 1): 80,
         (4, 2): 84}


def handmade_results(spec: StudySpec, folder: StudyFolder, rate: Callable[[Job], float]
                     ) -> None:
    """Write the results.csv of ``spec`` into ``folder`` without training: each job's agent has
    mean success rate ``rate(job)`` (an integer % of 100 episodes), its two evaluation repeats
    that mean - 1 and + 1."""
    from doe.run.jobs import study_jobs

    rows = []
    for job in study_jobs(spec):
        y = rate(job)
        for repeat, r in ((1, y - 1), (2, y + 1)):
            rows.append({"std_order": job.std_order, "run_order": job.run_order, **job.levels,
                         "seed": job.seed, "repeat": repeat, "episodes": 100, "successes": r,
                         "collisions": 100 - r, "timeouts": 0, "success_rate": float(r)})
    folder.write_results(pd.DataFrame(rows))


def handmade_study(root: Path) -> tuple[Path, pd.DataFrame]:
    """The tiny study in 2 replicates planned in ``root/tiny`` with a results.csv made from
    RATES (no training); and its agents: std_order, seed, coded levels and mean rate ``y``."""
    from doe.design.spec import StudySpec
    from doe.run.folder import StudyFolder
    from doe.run.jobs import study_jobs

    (root / "tiny.yaml").write_text(yaml.safe_dump(
        {**TINY, "design": {**TINY["design"], "replicates": 2}}, sort_keys=False))
    spec = StudySpec.load(root / "tiny.yaml")
    folder = StudyFolder(root / "tiny")
    folder.write_plan(spec)
    handmade_results(spec, folder, lambda job: RATES[job.point, job.replicate])
    agents = [{"std_order": job.std_order, "seed": job.seed, "y": RATES[job.point, job.replicate],
               **{n: -1 if job.levels[n] == f.low else 1 for n, f in spec.factors.items()}}
              for job in study_jobs(spec)]
    return folder.path, pd.DataFrame(agents)


def handmade_surface_study(root: Path, design: dict, truth: Callable[[np.ndarray], float],
                           noise: float = 1.5) -> tuple[Path, pd.DataFrame]:
    """TINY's factors in the response-surface ``design``, planned in ``root/surface`` with a
    results.csv made from ``truth`` (of the coded levels) plus N(0, noise^2) rounded to a
    whole %; and its agents: std_order, coded levels (one column per factor) and mean rate y."""
    from doe.design.spec import StudySpec
    from doe.run.folder import StudyFolder
    from doe.run.jobs import study_jobs

    (root / "surface.yaml").write_text(yaml.safe_dump(
        {**TINY, "name": "surface", "design": design}, sort_keys=False))
    spec = StudySpec.load(root / "surface.yaml")
    folder = StudyFolder(root / "surface")
    folder.write_plan(spec)
    coded = spec.runs.set_index("std_order")[[f"{n}_coded" for n in spec.factor_names]]
    rng = np.random.default_rng(2)
    rates = {job.std_order: float(np.clip(round(truth(coded.loc[job.std_order].to_numpy(float))
                                                + rng.normal(0, noise)), 2, 98))
             for job in study_jobs(spec)}
    handmade_results(spec, folder, lambda job: rates[job.std_order])
    agents = pd.DataFrame([{"std_order": s, **dict(zip(spec.factor_names, coded.loc[s])),
                            "y": y} for s, y in rates.items()]).sort_values("std_order")
    return folder.path, agents.reset_index(drop=True)


def kill_9_when(args: list[str], log: Path, ready: Callable[[], bool]) -> None:
    """Start `python -m doe.cli ARGS` (this tree's code) in its own session, output to ``log``,
    and kill -9 it and its workers once ``ready()`` holds; fail if it ends before that."""
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    with open(log, "a") as out:
        proc = subprocess.Popen([sys.executable, "-m", "doe.cli", *map(str, args)], stdout=out,
                                stderr=subprocess.STDOUT, env=env, start_new_session=True)
    try:
        for _ in range(60_000):  # at most about 10 minutes
            if ready() or proc.poll() is not None:
                break
            time.sleep(0.01)
        assert proc.poll() is None, log.read_text()
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
