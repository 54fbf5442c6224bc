"""`doe plan`'s wall-time estimate against whole `doe run` commands (process and pool start, the
jobs, the analysis), and the fixed costs the estimate adds, measured.

    .venv/bin/python bench/bench_estimate.py                  # smoke at 2000 and 8000 steps

For each size: the wall time of a fresh `doe run studies/smoke.yaml --jobs 2` subprocess, the
estimate ``StudySpec.wall_time_estimate(2)`` and their ratio. Then the fixed costs, each in a fresh
process: starting Python with the worker's imports (torch, the simulator: what each pool worker
pays once) and `doe analyze` of the finished study; and the training rate of one in-process
training, whose ratio to ``TRAIN_STEPS_PER_SECOND`` is the load factor that turns the measured
fixed costs into seconds on the unloaded reference machine. On a loaded machine compare ratios.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from doe.design.spec import TRAIN_STEPS_PER_SECOND, StudySpec

ROOT = Path(__file__).resolve().parents[1]


def timed(*args: str) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, *args], check=True, capture_output=True, cwd=ROOT)
    return time.perf_counter() - start


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        paths = {}
        for steps in (2000, 8000):
            data = yaml.safe_load((ROOT / "studies" / "smoke.yaml").read_text())
            data["base"]["train"]["total_steps"] = steps
            paths[steps] = Path(tmp) / f"smoke-{steps}.yaml"
            paths[steps].write_text(yaml.safe_dump(data))
        start_up = timed("-c", "import doe.run.worker")
        train = timed("-m", "doe.cli", "train", str(paths[8000]), "--out", f"{tmp}/one",
                      "--no-baselines") - start_up
        load = TRAIN_STEPS_PER_SECOND / (8000 / train)
        for steps, path in paths.items():
            estimate = StudySpec.load(path).wall_time_estimate(2)
            wall = timed("-m", "doe.cli", "run", str(path), "--out", f"{tmp}/{steps}", "--jobs",
                         "2")
            print(f"smoke at {steps} steps: doe run {wall:.1f} s, estimate {estimate:.1f} s, "
                  f"measured / estimated {wall / estimate:.2f}, / (estimated x load factor) "
                  f"{wall / estimate / load:.2f}")
        analysis = timed("-m", "doe.cli", "analyze", f"{tmp}/2000")
        print(f"worker start (imports) {start_up:.1f} s, doe analyze {analysis:.1f} s, one "
              f"training of 8000 steps {train:.1f} s: load factor {load:.2f} -> at reference: "
              f"start {start_up / load:.1f} s, analysis {analysis / load:.1f} s")


if __name__ == "__main__":
    main()
