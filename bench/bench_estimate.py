"""`doe plan`'s wall-time estimate against whole `doe run` commands (process and pool start, the
jobs, the analysis), and the constants the estimate uses, measured.

    .venv/bin/python bench/bench_estimate.py                  # smoke at 2000 and 8000 steps
    .venv/bin/python bench/bench_estimate.py --first          # and studies/first.yaml (8 x 150k)

First the rates of doe/run/estimate.py on this machine: one agent trained alone and a pack of
8 for ``--steps`` steps each in this process (TRAIN_STEPS_PER_SECOND, PACK_AGENT_SHARE) and the
alone agent's 3 x 1000-episode evaluation (EVAL_EPISODES_PER_SECOND), beside the constants.
Then for each study: the wall time of a fresh `doe run studies/smoke.yaml --jobs 2` subprocess, the
estimate ``study_seconds(spec, 2)`` and their ratio. Then the fixed costs, each in a fresh
process: starting Python with the worker's imports (torch, the simulator: what each pool worker
pays once) and `doe analyze` of the finished study; and the training rate of one in-process
training, whose ratio to ``TRAIN_STEPS_PER_SECOND`` is the load factor that turns the measured
fixed costs into seconds on the unloaded reference machine. On a loaded machine compare ratios.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from agent.config import resolve_config
from agent.train import train_many
from doe.design.spec import StudySpec
from doe.run import estimate

ROOT = Path(__file__).resolve().parents[1]


def timed(*args: str) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, *args], check=True, capture_output=True, cwd=ROOT)
    return time.perf_counter() - start


def timed_pack(configs: list, out: str) -> tuple[float, float]:
    """Seconds of training and of evaluation of ``train_many`` on ``configs``."""
    marks: dict[str, float] = {}

    def progress(phase: str, done: int, total: int) -> None:
        if phase == "train":  # the last one ends the training
            marks[phase] = time.perf_counter()

    start = time.perf_counter()
    train_many(configs, [f"{out}-{i}" for i in range(len(configs))], progress=progress)
    end = time.perf_counter()
    return marks["train"] - start, end - marks["train"]


def calibrate(steps: int, tmp: str) -> None:
    """Measure the estimate's rates with default dqn/train settings and print them."""
    warm = resolve_config(None, {"train.total_steps": 3000, "eval.episodes": 10, "eval.repeats": 1})
    timed_pack([warm], f"{tmp}/warm")  # imports and compilations a worker pays once
    configs = [resolve_config(None, {"train.total_steps": steps, "seed": s}) for s in range(8)]
    alone, evaluation = timed_pack(configs[:1], f"{tmp}/alone")
    pack, _ = timed_pack(configs, f"{tmp}/pack")
    episodes = configs[0].eval.repeats * configs[0].eval.episodes
    print(f"alone, {steps:,} steps: {alone:.1f} s = {steps / alone:,.0f} steps/s "
          f"(TRAIN_STEPS_PER_SECOND {estimate.TRAIN_STEPS_PER_SECOND}); pack of 8: {pack:.1f} s "
          f"-> PACK_AGENT_SHARE {(pack / alone - 1) / 7:.3f} ({estimate.PACK_AGENT_SHARE}); "
          f"evaluation "
          f"{episodes / evaluation:,.0f} episodes/s (EVAL_EPISODES_PER_SECOND "
          f"{estimate.EVAL_EPISODES_PER_SECOND})", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=30_000, help="steps of the calibration")
    parser.add_argument("--first", action="store_true", help="also time studies/first.yaml")
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        calibrate(args.steps, tmp)
        paths = {}
        for steps in (2000, 8000):
            data = yaml.safe_load((ROOT / "studies" / "smoke.yaml").read_text())
            data["base"]["train"]["total_steps"] = steps
            paths[steps] = Path(tmp) / f"smoke-{steps}.yaml"
            paths[steps].write_text(yaml.safe_dump(data))
        studies: dict[str, Path] = {str(k): v for k, v in paths.items()}
        if args.first:
            studies["first"] = ROOT / "studies" / "first.yaml"
        for name, path in studies.items():
            estimate_s = estimate.study_seconds(StudySpec.load(path), 2)
            wall = timed("-m", "doe.cli", "run", str(path), "--out", f"{tmp}/{name}", "--jobs", "2")
            label = f"smoke at {name} steps" if name.isdigit() else str(path.relative_to(ROOT))
            print(f"{label}: doe run {wall:.1f} s, estimate {estimate_s:.1f} s, measured / "
                  f"estimated {wall / estimate_s:.2f}", flush=True)
        start_up = timed("-c", "import doe.run.worker")
        analysis = timed("-m", "doe.cli", "analyze", f"{tmp}/2000")
        print(f"worker start (imports) {start_up:.1f} s (START_SECONDS {estimate.START_SECONDS}), "
              f"doe analyze {analysis:.1f} s (ANALYSIS_SECONDS {estimate.ANALYSIS_SECONDS})")

if __name__ == "__main__":
    main()
