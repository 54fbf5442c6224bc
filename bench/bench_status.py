"""`doe status` wall time, against the same command with torch imported first (as it was before
`agent/files.py`: doe.run.jobs imported torch through agent.checkpoint).

    .venv/bin/python bench/bench_status.py runs/paper

Each variant runs ``--repeats`` times in a fresh interpreter; prints the best of each and the ratio.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

STATUS = (
    "import runpy, sys\nsys.argv = ['doe', 'status', {folder!r}]\n{before}"
    "try:\n    runpy.run_module('doe.cli', run_name='__main__')\nexcept SystemExit:\n    pass\n"
)


def best_wall(code: str, repeats: int) -> float:
    """The fastest of ``repeats`` runs of ``python -c code`` (s)."""
    walls = []
    for _ in range(repeats):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
        walls.append(time.perf_counter() - start)
    return min(walls)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="a study folder")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    today = best_wall(STATUS.format(folder=str(args.folder), before=""), args.repeats)
    before = best_wall(
        STATUS.format(folder=str(args.folder), before="import torch\n"), args.repeats
    )
    print(
        f"doe status {args.folder}: {today:.2f} s; with torch imported first (before) "
        f"{before:.2f} s: x{before / today:.2f}"
    )


if __name__ == "__main__":
    main()
