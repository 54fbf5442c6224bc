"""`doe tune`: Optuna trials as resumable runner jobs in a SQLite storage. A `doe tune` killed
with kill -9 and rerun ends with exactly the trials of an uninterrupted run (none lost, none
duplicated, no job trained twice), whatever the pool; bad requests exit 2 with one message."""

from __future__ import annotations

import optuna
import pandas as pd
from doe_cli import kill_9_when, run
from test_trainer import RESUMABLE, study

FACTORS = {"x": {"low": 1, "high": 2, "path": "x"}, "y": {"low": 0, "high": 5, "path": "y"}}


def test_kill_9_during_tune_then_rerun_gives_the_trials_of_an_uninterrupted_run(tmp_path):
    spec_file = study(tmp_path / "spec", "resumable_tuned", RESUMABLE, FACTORS)
    args = ["tune", spec_file, "--sampler", "tpe", "--trials", "6", "--batch", "2"]
    reference, out = tmp_path / "reference", tmp_path / "out"
    code, text = run(*args, "--out", reference, "--jobs", "2")
    assert code == 0, text
    # killed once the second batch checkpointed: trial 0 or 1 told, 2 or 3 half trained
    kill_9_when([*args, "--out", out, "--jobs", "2"], tmp_path / "log.txt",
                lambda: bool(list(out.glob("tune/tpe/jobs/t000[23]/checkpoint.json"))))
    storage = f"sqlite:///{out / 'tune' / 'optuna.db'}"
    states = [t.state for t in optuna.load_study(study_name="tpe", storage=storage).trials]
    assert optuna.trial.TrialState.RUNNING in states and len(states) < 6
    code, text = run(*args, "--out", out, "--jobs", "1")
    assert code == 0, text
    trials = pd.read_csv(out / "tune" / "tpe" / "trials.csv")
    assert trials.number.tolist() == list(range(6)) and set(trials.state) == {"complete"}
    assert (out / "tune" / "tpe" / "trials.csv").read_bytes() == \
        (reference / "tune" / "tpe" / "trials.csv").read_bytes()
    assert len(optuna.load_study(study_name="tpe", storage=storage).trials) == 6
    for n in range(6):
        log = (out / "tune" / "tpe" / "jobs" / f"t{n:04d}" / "job.log").read_text()
        assert log.count("done in") == 1, log
    # the trials are spread over the ranges, each with its own training seed
    assert trials.x.between(1, 2).all() and trials.y.between(0, 5).all()
    assert trials.seed.nunique() == 6 and trials.x.nunique() == 6


def test_bad_tune_requests_exit_2_with_one_message(tmp_path):
    spec_file = study(tmp_path / "spec", "resumable_tuned2", RESUMABLE, FACTORS)
    out = tmp_path / "out"
    for flags, message in ((["--sampler", "cma"], "one of tpe, random, gp"),
                           (["--trials", "0"], "--trials"), (["--batch", "0"], "--batch")):
        code, text = run("tune", spec_file, "--out", out, "--trials", "2", *flags)
        assert code == 2 and message in text, text
        assert not out.exists()
    args = ["tune", spec_file, "--out", out, "--sampler", "random", "--jobs", "1"]
    code, text = run(*args, "--trials", "2", "--batch", "2")
    assert code == 0, text
    code, text = run(*args, "--trials", "4", "--batch", "3")
    assert code == 2 and "made with batch 2" in text, text
    assert len(pd.read_csv(out / "tune" / "random" / "trials.csv")) == 2
