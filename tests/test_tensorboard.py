"""TensorBoard runs of a study, read back with TensorBoard's own reader: the training scalars
equal train_log.csv's rows (also across an interrupted and resumed training), and each job's
HParams record holds its design point and its results.csv responses."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from doe_cli import TINY, run
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
from tensorboard.plugins.hparams import plugin_data_pb2
from test_agent_train import Corridor, tiny_config

from agent.tensorboard import SCALAR_TAGS
from agent.train import train


class Interrupt(Exception):
    pass


def read_run(path: Path) -> EventAccumulator:
    events = EventAccumulator(str(path), size_guidance={"scalars": 0})
    events.Reload()
    return events


def assert_scalars_equal_log(events: EventAccumulator, log: pd.DataFrame) -> None:
    """Every column of ``log`` but env_steps is the scalar train/<column>, once per step."""
    assert set(events.Tags()["scalars"]) >= set(SCALAR_TAGS.values())
    assert set(SCALAR_TAGS) == set(log.columns) - {"env_steps"}
    for column, tag in SCALAR_TAGS.items():
        scalars = events.Scalars(tag)
        assert [s.step for s in scalars] == log.env_steps.tolist(), tag
        np.testing.assert_allclose([s.value for s in scalars], log[column], rtol=1e-6,
                                   err_msg=tag)  # float32 in the event file; NaN == NaN


def test_scalars_equal_the_log_after_an_interrupted_training_resumes(tmp_path):
    config = tiny_config(**{"train.checkpoint_every": 1600})  # rows every 800 steps
    out, board = tmp_path / "run", tmp_path / "board"

    def stop(phase, done, total):
        if phase == "train" and done >= 2500:  # rows up to 2400 written, checkpoint at 1600
            raise Interrupt

    with pytest.raises(Interrupt):
        train(config, out, progress=stop, make_env=Corridor, tensorboard=board)
    before = read_run(board)
    assert [s.step for s in before.Scalars("train/loss")] == [800, 1600, 2400]
    train(config, out, resume=True, make_env=Corridor, tensorboard=board)
    log = pd.read_csv(out / "train_log.csv")
    assert log.env_steps.tolist() == list(range(800, 8001, 800))
    assert log.mean_length.between(1, 40).all() and log.mean_q.notna().all()
    assert_scalars_equal_log(read_run(board), log)

    train(config, out, make_env=Corridor, tensorboard=board)  # afresh: the old files go
    assert_scalars_equal_log(read_run(board), pd.read_csv(out / "train_log.csv"))


def session_hparams(events: EventAccumulator) -> dict[str, float]:
    content = events.PluginTagToContent("hparams")["_hparams_/session_start_info"]
    info = plugin_data_pb2.HParamsPluginData.FromString(content).session_start_info
    return {k: v.number_value for k, v in info.hparams.items()}


def test_a_study_run_with_tensorboard_reads_back(tmp_path):
    (tmp_path / "tiny.yaml").write_text(yaml.safe_dump(TINY, sort_keys=False))
    folder = tmp_path / "tiny"
    code, out = run("run", tmp_path / "tiny.yaml", "--out", folder, "--jobs", "1",
                    "--tensorboard", "--no-analyze")
    assert code == 0, out
    results = pd.read_csv(folder / "results.csv")
    runs = sorted(p.name for p in (folder / "tensorboard").iterdir())
    assert runs == sorted(f"p{p:03d}-r1-s{s}" for p, s in
                          results.groupby("std_order").seed.first().items())
    for (point, seed), rows in results.groupby(["std_order", "seed"]):
        events = read_run(folder / "tensorboard" / f"p{point:03d}-r1-s{seed}")
        assert_scalars_equal_log(events, pd.read_csv(folder / f"jobs/p{point:03d}-r1"
                                                              "/train_log.csv"))
        levels = rows.iloc[0][["a2", "a3", "a5"]].to_dict()
        assert session_hparams(events) == pytest.approx(
            {**levels, "point": point, "replicate": 1, "seed": seed})
        for name in ("success_rate", "collisions", "train_success_rate", "mean_steps"):
            (value,) = [s.value for s in events.Scalars(f"result/{name}")]
            assert value == pytest.approx(rows[name].mean(), rel=1e-6), name


def test_without_the_package_the_run_is_refused_and_writes_nothing(tmp_path, monkeypatch):
    find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "tensorboard" else find_spec(name, *a))
    (tmp_path / "tiny.yaml").write_text(yaml.safe_dump({**TINY, "run": {"tensorboard": True}}))
    code, out = run("run", tmp_path / "tiny.yaml", "--out", tmp_path / "tiny")
    assert code == 2
    assert out.startswith(f"{tmp_path / 'tiny.yaml'}: run.tensorboard: the tensorboard package")
    assert "pip install 'navdoe[tensorboard]'" in out
    assert not (tmp_path / "tiny").exists()
