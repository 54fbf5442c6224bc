"""The CLI's common behaviour: help lists every command, and every refused input -- an unknown
command or flag, a missing argument, a bad value, a bad file -- is one line `error: ...` on
stderr with exit status 2 and nothing on stdout."""

import os
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import pytest

COMMANDS = ("plan", "run", "status", "analyze", "report", "confirm", "trajectories", "train",
            "evaluate", "baseline", "rollout", "scenario", "robot", "tune", "compare")


SMOKE = str(Path(__file__).resolve().parents[1] / "studies" / "smoke.yaml")


def doe(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "doe.cli", *args], capture_output=True,
                          text=True, env={**os.environ, "COLUMNS": "200"})


def test_help_lists_every_command_and_version_is_the_package_version():
    out = doe("--help")
    assert out.returncode == 0 and "Design of Experiments" in out.stdout
    listed = {line.split()[1] for line in out.stdout.splitlines()
              if line.startswith("│ ") and len(line.split()) > 1}
    assert listed >= set(COMMANDS)
    out = doe("--version")
    assert (out.returncode, out.stdout) == (0, f"navdoe {version('navdoe')}\n")


@pytest.mark.parametrize("args, message", [
    (["no-such-command"], "error: No such command 'no-such-command'."),
    (["run", SMOKE, "--no-such-flag"], "error: No such option: --no-such-flag"),
    (["run"], "error: Missing argument 'study'."),
    (["run", SMOKE, "--jobs", "many"], "error: Invalid value for '--jobs'"),
    (["plan", "no/such/study.yaml"], "error: no/such/study.yaml: a readable study YAML file"),
    (["train", SMOKE, "--out", "x", "--set", "seed=3"],
     "error: --set: seed: a config key other than seed (the seed is --seed N)"),
])
def test_refused_input_is_one_error_line_and_exit_2(args, message):
    out = doe(*args)
    assert out.returncode == 2
    assert out.stdout == ""
    lines = out.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(message), out.stderr
