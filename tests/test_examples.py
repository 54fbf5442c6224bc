"""The example studies of examples/ (README "Your own training"): each loads as shipped, and runs
and analyses with `doe run`, confirms and reports on a tiny budget (a copy of its folder, budget
cut to seconds)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest
import yaml
from doe_cli import run

from doe.design.spec import StudySpec
from doe.run.trainer import study_trainer

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TINY = {  # per example: the base keys that cut its budget to seconds
    "cartpole_dqn": {"train": {"total_steps": 600, "num_envs": 4}, "eval": {"episodes": 3},
                     "dqn": {"hidden": [16], "batch_size": 32, "buffer_size": 1000,
                             "learning_starts": 100, "train_every": 4, "reward_scale": 1.0}},
    "cartpole_sb3": {"ppo": {"n_steps": 64, "batch_size": 32}, "total_timesteps": 128,
                     "eval_episodes": 2},
}


def needs(example: str) -> None:
    if example == "cartpole_sb3":
        pytest.importorskip("stable_baselines3", reason="the extra navdoe[sb3]")


@pytest.mark.parametrize("example", sorted(TINY))
def test_example_study_loads_as_shipped(example):
    needs(example)
    spec = StudySpec.load(EXAMPLES / example / "study.yaml")
    assert spec.trainer is not None and study_trainer(spec).ref == spec.trainer


@pytest.mark.parametrize("example", sorted(TINY))
def test_example_study_runs_and_analyses_on_a_tiny_budget(example, tmp_path):
    needs(example)
    folder = tmp_path / example
    shutil.copytree(EXAMPLES / example, folder)
    data = yaml.safe_load((folder / "study.yaml").read_text())
    data.update(base=TINY[example], design={"type": "fractional", "generators": ["C = AB"]})
    (folder / "study.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    code, out = run("run", folder / "study.yaml", "--out", tmp_path / "out", "--jobs", "1")
    assert code == 0, out
    table = pd.read_csv(tmp_path / "out" / "results.csv")
    assert len(table) == 4 and table.mean_return.between(1, 500).all()
    assert (tmp_path / "out" / "analysis" / "effects.csv").is_file()
    code, out = run("confirm", tmp_path / "out", "--seeds", "2")
    assert code == 0, out
    confirmed = pd.read_csv(tmp_path / "out" / "confirm.csv")
    assert confirmed[confirmed.row == "agent"].mean_return.between(1, 500).all()
    code, out = run("report", tmp_path / "out")
    assert code == 0, out
    assert "## 6. Confirmation" in (tmp_path / "out" / "report" / "report.md").read_text()
