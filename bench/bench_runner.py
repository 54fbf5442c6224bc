"""Wall time of whole studies through `doe run`'s runner, on 1 and 2 workers, and the speed-up.

    .venv/bin/python bench/bench_runner.py                     # smoke + paper at 20k steps
    .venv/bin/python bench/bench_runner.py --steps 50000 --episodes 1000

Prints, for studies/smoke.yaml and for studies/paper-1seed.yaml with a reduced budget (``--steps``
training steps, ``--episodes`` per evaluation repeat; the rest as in the study): the wall time
of a fresh run (plan + jobs + results.csv, no analysis) on 1 worker (in-process) and on 2 loky
workers, the speed-up 1 -> 2, the reduced paper study again with packs of ``--pack`` agents on
2 workers (and its speed-up over packs of 1), each run's results.csv checked byte-identical to
the 1-worker run, and the estimate of ``doe.run.estimate.study_seconds`` beside the measurement.
The machine's load average is printed first: on a shared machine, other processes take cores
from the workers.
"""

from __future__ import annotations

import argparse
import io
import os
import tempfile
import time
from pathlib import Path

import yaml
from rich.console import Console

from doe.design.spec import StudySpec
from doe.run.backends import pool_spec
from doe.run.estimate import study_seconds
from doe.run.folder import StudyFolder
from doe.run.runner import run_study

STUDIES = Path(__file__).resolve().parents[1] / "studies"


def load(path: Path, base: dict | None = None, pack: int = 1) -> StudySpec:
    data = yaml.safe_load(path.read_text())
    for section, values in (base or {}).items():
        data.setdefault("base", {}).setdefault(section, {}).update(values)
    data["run"] = {"pack": pack}
    return StudySpec.from_yaml(yaml.safe_dump(data, sort_keys=False), source=path)


def timed_run(spec: StudySpec, workers: int) -> tuple[float, bytes]:
    """Seconds of a fresh run on ``workers`` loky workers, and its results.csv."""
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        report = run_study(spec, StudyFolder(Path(tmp)), pool_spec("loky", workers, None),
                           console=Console(file=io.StringIO()))
        seconds = time.perf_counter() - start
        assert report.results is not None, report.failed
        return seconds, report.results.read_bytes()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="training steps (paper study)")
    parser.add_argument("--episodes", type=int, default=1000, help="episodes per repeat (paper)")
    parser.add_argument("--pack", type=int, default=4, help="agents per pack in the packed run")
    args = parser.parse_args()
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} (1 min)")
    reduced = {"train": {"total_steps": args.steps}, "eval": {"episodes": args.episodes}}
    studies = {"smoke": load(STUDIES / "smoke.yaml"),
               f"paper @ {args.steps:,} steps": load(STUDIES / "paper-1seed.yaml", reduced)}
    for name, spec in studies.items():
        one, reference = timed_run(spec, 1)
        two, out = timed_run(spec, 2)
        assert out == reference, "results.csv differs between 1 and 2 workers"
        print(f"{name} ({spec.trainings} trainings): 1 worker {one:.1f} s, 2 workers {two:.1f} s, "
              f"speed-up {one / two:.2f}x; estimate {study_seconds(spec, 1):.0f} s / "
              f"{study_seconds(spec, 2):.0f} s (measured / estimated on 2 workers: "
              f"{two / study_seconds(spec, 2):.2f})")
    packed = load(STUDIES / "paper-1seed.yaml", reduced, pack=args.pack)
    seconds, out = timed_run(packed, 2)
    assert out == reference, "results.csv differs with packs"
    print(f"paper @ {args.steps:,} steps, packs of {args.pack} on 2 workers: {seconds:.1f} s, "
          f"speed-up over packs of 1: {two / seconds:.2f}x (results.csv identical)")


if __name__ == "__main__":
    main()
