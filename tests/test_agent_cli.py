"""`doe train` and `doe baseline` end to end on the real simulator, with tiny budgets."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from PIL import Image

from agent.policy import load_policy
from doe.cli import main

TINY = """
name: tiny
seed: 3
factors:
  a1: {low: 0.01, high: 0.5, path: reward.a1}
  a3: {low: 0.01, high: 0.5, path: reward.a3}
base:
  env: {max_steps: 40}
  train: {total_steps: 1600, num_envs: 8, checkpoint_every: 800, log_every: 400}
  dqn: {learning_starts: 400, buffer_size: 2000, batch_size: 32, hidden: [16, 16]}
  eval: {episodes: 20, repeats: 2}
"""
EVAL_COLUMNS = ["repeat", "episodes", "successes", "collisions", "timeouts", "success_rate"]


def doe(*args: str | Path) -> subprocess.CompletedProcess[str]:
    """Run the real `doe` entry point in a subprocess."""
    return subprocess.run(
        [sys.executable, "-m", "doe.cli", *map(str, args)],
        capture_output=True,
        text=True,
        check=False,
    )


@pytest.fixture
def doe_here(monkeypatch, capsys):
    """Run `doe` in this process (fast): returns (exit status, stdout, stderr)."""

    def run(*args: str | Path) -> tuple[int, str, str]:
        monkeypatch.setattr(sys, "argv", ["doe", *map(str, args)])
        with pytest.raises(SystemExit) as exit_info:
            main()
        captured = capsys.readouterr()
        return exit_info.value.code, captured.out, captured.err

    return run


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("study") / "tiny.yaml"
    path.write_text(TINY)
    return path


@pytest.fixture(scope="module")
def trained(study, tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess[str]]:
    out = tmp_path_factory.mktemp("trained") / "run"
    return out, doe("train", study, "--out", out, "--set", "reward.a3=0.5", "--set", "dqn.lr=0.002")


def test_doe_train_end_to_end(trained):
    out, res = trained
    assert res.returncode == 0, res.stderr
    ev = pd.read_csv(out / "eval.csv")
    assert list(ev.columns[:6]) == EVAL_COLUMNS and len(ev) == 2
    assert (ev.successes + ev.collisions + ev.timeouts == 20).all()
    assert "success" in res.stdout and "oracle" in res.stdout and "dwa" in res.stdout
    for name in ("dwa", "oracle"):
        assert len(pd.read_csv(out / "baselines" / name / "eval.csv")) == 2
    log = pd.read_csv(out / "train_log.csv")
    assert log.env_steps.tolist() == [400, 800, 1200, 1600]
    assert (out / "learning_curve.png").stat().st_size > 10_000
    net, config = load_policy(out)
    assert (config.reward.a3, config.dqn.lr, config.seed) == (0.5, 0.002, 3)
    n_actions = len(config.env.linear_speeds) * len(config.env.angular_rates)
    assert net(torch.zeros(1, 27)).shape == (1, n_actions)  # 24 beams + 3 goal features


@pytest.mark.parametrize(
    "option, key",
    [
        ("reward.a9=1", "reward.a9"),
        ("reward.a3=abc", "reward.a3"),
        ("train.total_steps=-5", "train.total_steps"),
        ("dqn.hidden=[64, x]", "dqn.hidden"),
        ("reward.a3", "reward.a3"),
    ],
)
def test_bad_set_is_one_clear_error_and_writes_nothing(doe_here, study, tmp_path, option, key):
    out = tmp_path / "run"
    code, _, err = doe_here("train", study, "--out", out, "--set", option)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "--set" in lines[0] and key in lines[0], err
    assert not out.exists()


def test_bad_base_names_the_study_file(doe_here, tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(TINY.replace("base:", "base:\n  reward: {a1: abc}"))
    code, _, err = doe_here("train", path, "--out", tmp_path / "run")
    assert code == 2 and "bad.yaml" in err and "reward.a1" in err


def test_baseline_command(tmp_path):
    out = tmp_path / "oracle"
    res = doe(
        "baseline",
        "oracle",
        "--scenario",
        "train",
        "--set",
        "eval.episodes=30",
        "--set",
        "eval.repeats=1",
        "--out",
        out,
    )
    assert res.returncode == 0, res.stderr
    ev = pd.read_csv(out / "eval.csv")
    assert (
        ev.episodes.tolist() == [30] and ev.successes[0] >= 25
    )  # the privileged planner rarely fails


def test_baseline_and_rollout_refuse_bad_names(doe_here, tmp_path):
    code, _, err = doe_here("baseline", "nope", "--scenario", "train")
    assert code == 2 and "dwa, oracle" in err
    code, _, err = doe_here("baseline", "dwa", "--scenario", "no-such-scenario")
    assert code == 2 and "no-such-scenario" in err
    code, _, err = doe_here("rollout", tmp_path / "missing", "--out", tmp_path / "x.png")
    assert code == 2 and "policy.pt" in err


def test_rollout_draws_trajectories(trained, doe_here, tmp_path):
    out, _ = trained
    png, gif = tmp_path / "roll.png", tmp_path / "roll.gif"
    res = doe(
        "rollout",
        out,
        "--scenario",
        "train",
        "--episodes",
        "2",
        "--out",
        png,
        "--gif",
        "--set",
        "env.max_steps=8",
    )
    assert res.returncode == 0, res.stderr
    with Image.open(png) as im:
        assert im.format == "PNG" and im.width > 300
    with Image.open(gif) as im:
        assert im.format == "GIF" and im.n_frames >= 2
    assert res.stdout.count(" steps") == 2
    code, stdout, err = doe_here(
        "rollout", "oracle", "--scenario", "train", "--out", tmp_path / "oracle.png"
    )
    assert code == 0 and "success in" in stdout, err
    code, _, err = doe_here("rollout", out, "--out", tmp_path / "roll.jpg")
    assert code == 2 and "--out" in err and not (tmp_path / "roll.jpg").exists()
    # under the map planner, the map the first episode built is drawn beside the trajectories
    code, stdout, err = doe_here("rollout", "dwa", "--scenario", "E1-2", "--out",
                                 tmp_path / "maze.png", "--set", "nav.planner=map")
    assert code == 0 and "maze_map.png" in stdout.replace("\n", ""), err  # rich wraps lines
    with Image.open(tmp_path / "maze_map.png") as im:
        pixels = np.asarray(im.convert("RGB")).reshape(-1, 3).astype(int)
    map_red = (np.abs(pixels - [234, 154, 154]).sum(axis=1) < 40).mean()  # occupied cells
    assert map_red > 0.01


def test_evaluate_a_trained_policy_on_another_scenario(trained, doe_here, tmp_path):
    out, _ = trained
    args = ("--scenario", "lab", "--set", "eval.episodes=15", "--set", "eval.repeats=2")
    code, stdout, err = doe_here("evaluate", out, *args, "--out", tmp_path / "lab")
    assert code == 0, err
    ev = pd.read_csv(tmp_path / "lab" / "eval.csv")
    assert ev.episodes.tolist() == [15, 15]
    assert (ev.successes + ev.collisions + ev.timeouts == 15).all()
    assert "lab" in stdout


def test_evaluate_on_a_suite_prints_each_world_and_the_pooled_figures(trained, doe_here,
                                                                       tmp_path):
    out, _ = trained
    args = ("--set", "eval.episodes=12", "--set", "eval.repeats=1", "--out", tmp_path / "suite")
    code, stdout, err = doe_here("evaluate", out, "--scenarios", "lab", "E1-1", *args)
    assert code == 0, err
    suite = pd.read_csv(tmp_path / "suite" / "suite.csv")
    assert suite.scenario.tolist() == ["lab", "E1-1", "pooled"]
    assert suite.episodes.tolist() == [12, 12, 24]
    assert suite.successes.iloc[2] == suite.successes.iloc[:2].sum()
    for world in ("lab", "E1-1"):
        episodes = pd.read_csv(tmp_path / "suite" / world / "episodes.csv")
        assert {"pair", "spl", "barn_score"} <= set(episodes.columns)
    assert "pooled" in stdout and "BARN" in stdout


def test_a_policy_whose_network_does_not_fit_its_action_table_is_refused(tmp_path):
    """A 5-output network saved with the 10-action default config cannot be run: exit 2."""
    from agent.config import TrainConfig
    from agent.network import QNetwork
    from agent.policy import save_policy

    save_policy(tmp_path / "p", QNetwork(27, 5, [8]).state_dict(), TrainConfig())
    res = doe("evaluate", tmp_path / "p", "--scenario", "test")
    assert res.returncode == 2
    assert "config.yaml: env: 5 actions" in res.stderr
