"""A study's own training (``trainer: "module:function"``): free factor paths, one results row
per job with a column per returned key, the analysis recovering known effects, resume after
kill -9, and every bad trainer refused with one message.

The trainers here are small modules written into the study's folder; each test module name is
its own (a module is imported once per process).
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from doe_cli import kill_9_when, run
from scipy import stats

from doe.design.spec import StudySpec
from doe.run.jobs import JobFolder, study_jobs
from doe.run.trainer import study_trainer
from navdoe.errors import InputError

# score = 10 + 2 A - 1.5 B + 0.8 A:B + 0 C + N(0, 0.3) in coded units (A = opt.lr, B = net.width,
# C = batch); loss = 1 + 0.5 C + N(0, 0.1). Coded from the factors' levels, which the spec sets.
KNOWN = {"Constant": 10.0, "A": 2.0, "B": -1.5, "C": 0.0, "A:B": 0.8, "A:C": 0.0, "B:C": 0.0,
         "A:B:C": 0.0}
LINEAR = """
import numpy as np


def coded(value, low, high):
    return (value - (low + high) / 2) / ((high - low) / 2)


def train(config, out_dir, seed):
    rng = np.random.default_rng(seed)
    a = coded(config["opt"]["lr"], 0.001, 0.003)
    b = coded(config["net"]["width"], 32, 64)
    c = coded(config["batch"], 16, 48)
    assert config["fixed"] == "kept"
    score = 10 + 2 * a - 1.5 * b + 0.8 * a * b + rng.normal(0, 0.3)
    return {"score": score, "loss": 1 + 0.5 * c + rng.normal(0, 0.1)}
"""

# ten steps; a checkpoint after each (its step and the running total), resumed from
RESUMABLE = """
import json
import time

import numpy as np


def train(config, out_dir, seed):
    checkpoint = out_dir / "checkpoint.json"
    state = json.loads(checkpoint.read_text()) if checkpoint.exists() else {"step": 0, "total": 0}
    for step in range(state["step"], 10):
        rng = np.random.default_rng([seed, step])  # every draw from the seed, whatever resumed
        state = {"step": step + 1, "total": state["total"] + config["x"] * rng.normal(1, 0.1)}
        time.sleep(0.05)
        tmp = out_dir / "checkpoint.json.part"
        tmp.write_text(json.dumps(state))
        tmp.replace(checkpoint)
    (out_dir / "calls.txt").open("a").write("finished\\n")
    return {"total": state["total"] + config["y"]}
"""


def study(folder: Path, module: str, source: str, factors: dict, **extra) -> Path:
    """A study ``folder/study.yaml`` whose trainer is ``module:train`` written from ``source``."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{module}.py").write_text(textwrap.dedent(source))
    data = {"name": module, "seed": 5, "trainer": f"{module}:train", "factors": factors, **extra}
    path = folder / "study.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


LINEAR_FACTORS = {"A": {"low": 0.001, "high": 0.003, "path": "opt.lr"},
                  "B": {"low": 32, "high": 64, "path": "net.width"},
                  "C": {"low": 16, "high": 48, "path": "batch"}}


def test_analysis_recovers_the_known_effects_of_a_trainer(tmp_path):
    spec_file = study(tmp_path / "spec", "linear_trainer", LINEAR, LINEAR_FACTORS,
                      base={"opt": {"lr": 0.1, "momentum": 0.9}, "fixed": "kept"},
                      design={"replicates": 3, "center_points": 2})
    out = tmp_path / "out"
    code, text = run("run", spec_file, "--out", out, "--jobs", "2")
    assert code == 0, text
    table = pd.read_csv(out / "results.csv")
    assert list(table.columns) == ["std_order", "run_order", "A", "B", "C", "seed", "replicate",
                                   "center_point", "score", "loss"]
    assert len(table) == (8 + 2) * 3 and table.replicate.tolist().count(3) == 10
    job = JobFolder(out / "jobs" / "p001-r1").job()
    assert job["config"]["config"] == {"opt": {"lr": 0.001, "momentum": 0.9}, "fixed": "kept",
                                       "net": {"width": 32}, "batch": 16}

    # `doe run` analysed the first key the function returns; --response names another
    assert pd.read_csv(out / "analysis" / "prediction.csv").response.iloc[0] == "score"
    code, text = run("analyze", out, "--response", "loss")
    assert code == 0, text
    assert pd.read_csv(out / "analysis" / "prediction.csv").response.iloc[0] == "loss"
    code, text = run("analyze", out, "--response", "score")
    assert code == 0, text
    effects = pd.read_csv(out / "analysis" / "effects.csv").set_index("term")
    df = len(table) - len(KNOWN)
    t = stats.t.ppf(0.995, df)
    for term, coef in KNOWN.items():
        if term == "Constant":
            continue
        row = effects.loc[term]
        assert abs(row.coef - coef) <= t * row.se_coef, (term, row.coef, row.se_coef)
    assert effects.loc["A"].p_value < 1e-6 and effects.loc["A:B"].p_value < 1e-4
    # the spread of the residuals is the noise's: S near 0.3
    s = pd.read_csv(out / "analysis" / "model_summary.csv").s.iloc[0]
    assert 0.15 < s < 0.5
    code, text = run("status", out)
    assert code == 0 and "30 done" in text


def test_run_analyses_the_response_the_spec_names(tmp_path):
    spec_file = study(tmp_path / "spec", "linear_trainer2", LINEAR, LINEAR_FACTORS,
                      base={"fixed": "kept"}, analysis={"response": "loss"})
    spec = StudySpec.load(spec_file)
    assert spec.analysis.response == "loss"
    code, text = run("run", spec_file, "--out", tmp_path / "out", "--jobs", "1")
    assert code == 0, text
    prediction = pd.read_csv(tmp_path / "out" / "analysis" / "prediction.csv")
    assert prediction.response.iloc[0] == "loss"


def test_kill_9_during_a_trainer_run_then_rerun_gives_identical_results(tmp_path):
    factors = {"x": {"low": 1, "high": 2, "path": "x"}, "y": {"low": 0, "high": 5, "path": "y"}}
    spec_file = study(tmp_path / "spec", "resumable_trainer", RESUMABLE, factors)
    reference = tmp_path / "reference"
    code, text = run("run", spec_file, "--out", reference, "--jobs", "2", "--no-analyze")
    assert code == 0, text

    out = tmp_path / "out"
    kill_9_when(["run", spec_file, "--out", out, "--jobs", "2", "--no-analyze"],
                tmp_path / "log.txt", lambda: bool(list(out.glob("jobs/*/checkpoint.json"))))
    assert not (out / "results.csv").exists()
    code, text = run("run", spec_file, "--out", out, "--jobs", "2", "--no-analyze")
    assert code == 0, text
    assert (out / "results.csv").read_bytes() == (reference / "results.csv").read_bytes()
    logs = [(out / "jobs" / j / "job.log").read_text() for j in ("p001-r1", "p004-r1")]
    assert all(log.count("done in") == 1 for log in logs)


@pytest.mark.parametrize(("module", "trainer", "message"), [
    (None, "no_such_module:train", "an importable module 'no_such_module'"),
    ("has_no_train", "has_no_train:train", "a function 'train' in module 'has_no_train'"),
    ("not_callable", "not_callable:train", "a callable function(config: dict, out_dir: Path, "
     "seed: int)"),
    ("two_arguments", "two_arguments:train", "which cannot take those three arguments"),
    ("broken_import", "broken_import:train", "a module 'broken_import' that imports (got "
     "ZeroDivisionError"),
    (None, "no colon", "'package.module:function'"),
])
def test_a_bad_trainer_exits_2_with_one_message_and_writes_nothing(tmp_path, module, trainer,
                                                                  message):
    sources = {"has_no_train": "def fit(config, out_dir, seed):\n    return {}\n",
               "not_callable": "train = 3\n",
               "two_arguments": "def train(config, out_dir):\n    return {}\n",
               "broken_import": "1 / 0\n"}
    spec_file = study(tmp_path / "spec", module or "unused_module", sources.get(module, ""),
                      LINEAR_FACTORS)
    data = yaml.safe_load(spec_file.read_text())
    spec_file.write_text(yaml.safe_dump({**data, "trainer": trainer}))
    for command in ("plan", "run"):
        code, text = run(command, spec_file, "--out", tmp_path / "out")
        assert code == 2 and message in text and "trainer" in text, text
        assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("returned", "message"), [
    ('{"score": "high"}', "returned score='high': a finite number is expected"),
    ('{"score": float("nan")}', "returned score=nan: a finite number is expected"),
    ('[1, 2]', "returned list [1, 2], not a mapping"),
    ('{"seed": 1.0}', "returned the key 'seed'"),
    ('{"A": 1.0}', "returned the key 'A'"),
])
def test_a_wrong_return_is_a_failed_job_naming_the_key(tmp_path, returned, message):
    module = f"returns_{abs(hash(returned))}"
    source = f"def train(config, out_dir, seed):\n    return {returned}\n"
    spec_file = study(tmp_path / "spec", module, source, LINEAR_FACTORS,
                      design={"type": "fractional", "generators": ["C = AB"]})
    code, text = run("run", spec_file, "--out", tmp_path / "out", "--jobs", "1")
    assert code == 1 and message in text, text
    assert "4 of 4 jobs failed" in text
    state = JobFolder(tmp_path / "out" / "jobs" / "p001-r1").state()
    assert state["state"] == "failed" and message in state["error"]


def test_a_job_that_misses_a_key_another_returned_fails_naming_it(tmp_path):
    source = """
    def train(config, out_dir, seed):
        out = {"score": config["batch"] * 1.0}
        if config["opt"]["lr"] > 0.002:
            out["loss"] = 1.0
        return out
    """
    spec_file = study(tmp_path / "spec", "misses_a_key", source, LINEAR_FACTORS,
                      design={"type": "fractional", "generators": ["C = AB"]})
    code, text = run("run", spec_file, "--out", tmp_path / "out", "--jobs", "1")
    assert code == 1 and "2 of 4 jobs failed" in text, text
    assert "returned no 'loss', which job" in text
    assert not (tmp_path / "out" / "results.csv").exists()


def test_trainer_frees_factor_paths_and_checks_their_form(tmp_path):
    base = {"name": "free", "factors": {"lr": {"low": 0.1, "high": 0.2, "path": "ppo.lr"},
                                        "n": {"low": 1, "high": 2, "path": "ppo.n_steps"}}}
    with pytest.raises(InputError, match="factors.lr.path.*an existing numeric config key"):
        StudySpec.from_yaml(yaml.safe_dump(base), source="s.yaml")
    spec = StudySpec.from_yaml(yaml.safe_dump({**base, "trainer": "m:train"}), source="s.yaml")
    job = study_jobs(spec)[0]
    settings = study_trainer(spec, check=False).job_config(spec, job)["config"]
    assert settings == {"ppo": {"lr": job.levels["lr"], "n_steps": job.levels["n"]}}
    bad = [({"base": {"ppo": 3}}, "factors.lr.path", "ppo holds 3"),
           ({"base": {"ppo": {"lr": {"a": 1}}}}, "factors.lr.path", "ppo.lr holds"),
           ({"factors": {**base["factors"], "m": {"low": 0, "high": 1, "path": "ppo.lr.x"}}},
            "factors.m.path", "ppo.lr holds"),
           ({"factors": {**base["factors"], "m": {"low": 0, "high": 1, "path": "a..b"}}},
            "factors.m.path", "a dotted key"),
           ({"run": {"pack": 2}}, "run.pack", "1 with a trainer"),
           ({"trainer": "m"}, "trainer", "'package.module:function'")]
    for change, key, message in bad:
        with pytest.raises(InputError) as err:
            StudySpec.from_yaml(yaml.safe_dump({**base, "trainer": "m:train", **change}),
                                source="s.yaml")
        assert err.value.key == key and message in err.value.expected, (change, str(err.value))


def test_responses_json_holds_what_the_function_returned(tmp_path):
    spec_file = study(tmp_path / "spec", "linear_trainer3", LINEAR, LINEAR_FACTORS,
                      base={"fixed": "kept"},
                      design={"type": "fractional", "generators": ["C = AB"]})
    code, text = run("run", spec_file, "--out", tmp_path / "out", "--jobs", "1", "--no-analyze")
    assert code == 0, text
    table = pd.read_csv(tmp_path / "out" / "results.csv")
    assert len(table) == 4 and set(table.replicate) == {1}
    first = table.sort_values("std_order").iloc[0]
    saved = json.loads((tmp_path / "out" / "jobs" / "p001-r1" / "responses.json").read_text())
    assert np.isclose(saved["score"], first.score) and np.isclose(saved["loss"], first.loss)


def test_dask_runs_a_trainer_study_as_loky_does(tmp_path):
    pytest.importorskip("distributed")
    spec_file = study(tmp_path / "spec", "linear_trainer4", LINEAR, LINEAR_FACTORS,
                      base={"fixed": "kept"},
                      design={"type": "fractional", "generators": ["C = AB"]})
    for backend in ("loky", "dask"):
        code, text = run("run", spec_file, "--out", tmp_path / backend, "--jobs", "2",
                         "--backend", backend, "--no-analyze")
        assert code == 0, text
    assert (tmp_path / "dask" / "results.csv").read_bytes() == \
        (tmp_path / "loky" / "results.csv").read_bytes()


def test_plan_of_a_trainer_study_names_the_function(tmp_path):
    spec_file = study(tmp_path / "spec", "linear_trainer5", LINEAR, LINEAR_FACTORS)
    code, text = run("plan", spec_file, "--out", tmp_path / "out")
    assert code == 0, text
    assert "8 trainings" in text and "each one call of linear_trainer5:train" in text
    assert (tmp_path / "out" / "design.csv").is_file()


def test_a_study_folder_imports_its_trainer_from_the_specs_folder(tmp_path):
    # the folder's study.yaml lies elsewhere than the module: `doe plan` records where it is, and
    # a fresh process (a pool worker, a later command) that opens the folder imports it there
    spec_file = study(tmp_path / "spec", "linear_trainer6", LINEAR, LINEAR_FACTORS)
    code, text = run("plan", spec_file, "--out", tmp_path / "out")
    assert code == 0, text
    assert (tmp_path / "out" / "trainer_dir.txt").read_text().strip() == str(tmp_path / "spec")
    script = ("from pathlib import Path; from doe.run.folder import StudyFolder; "
              "from doe.run.trainer import study_trainer; "
              f"spec, _ = StudyFolder.open(Path({str(tmp_path / 'out')!r})); "
              "print(spec.trainer_dir, study_trainer(spec).ref)")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == [str(tmp_path / "spec"), "linear_trainer6:train"]
    (tmp_path / "out" / "trainer_dir.txt").unlink()  # a folder without the record: not found
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert done.returncode != 0 and "an importable module 'linear_trainer6'" in done.stderr


# y = 10 + 2 A + N(0, 0.1) in coded units (A = x, B = z inactive); a confirmation run (its folder
# in confirm/) adds the base config's `offset`, so that its verdict is known in advance
SHIFTED = """
import numpy as np


def train(config, out_dir, seed):
    rng = np.random.default_rng(seed)
    a = 2 * config["x"] - 1
    shift = config["offset"] if out_dir.parent.name == "confirm" else 0.0
    return {"y": 10 + 2 * a + shift + rng.normal(0, 0.1), "other": float(config["z"])}
"""
SHIFTED_FACTORS = {"A": {"low": 0, "high": 1, "path": "x"}, "B": {"low": 0, "high": 1, "path": "z"}}


def confirmed_trainer_study(folder: Path, module: str, goal: str, offset: float) -> Path:
    """The SHIFTED trainer over a 2^2 design in 2 replicates, run and confirmed with 3 seeds."""
    spec_file = study(folder / "spec", module, SHIFTED, SHIFTED_FACTORS,
                      base={"offset": offset}, design={"replicates": 2},
                      analysis={"response": "y", "goal": goal})
    out = folder / "out"
    code, text = run("run", spec_file, "--out", out, "--jobs", "2")
    assert code == 0, text
    code, text = run("confirm", out, "--seeds", "3")
    assert code == 0, text
    return out


@pytest.mark.parametrize(("goal", "corner", "verdict"), [("maximize", 1, "better"),
                                                          ("minimize", 0, "worse")])
def test_confirmation_of_a_trainer_follows_the_goal(tmp_path, goal, corner, verdict):
    """Confirmation runs 5 above what the study measured: at the maximum (A high, predicted 12)
    they do better than predicted, at the minimum (A low, predicted 8) worse."""
    out = confirmed_trainer_study(tmp_path, f"shifted_{goal}", goal, 5.0)
    every = pd.read_csv(out / "confirm.csv")
    assert set(every.row) == {"agent", "mean"}
    assert list(every.point.unique()) == ["recommended", "best observed"]  # B: mid-range, corner
    table = every[every.point == "recommended"]
    agents, mean = table[table.row == "agent"], table[table.row == "mean"].iloc[0]
    returned = [json.loads((out / "confirm" / f"agent-{k}" / "responses.json").read_text())["y"]
                for k in (1, 2, 3)]
    assert list(agents.y) == pytest.approx(returned)
    for k in (1, 2, 3):
        job = JobFolder(out / "confirm" / f"agent-{k}").job()
        assert job["config"]["config"]["x"] == corner and job["config"]["config"]["z"] == 0.5
    expected = 10 + 2 * (2 * corner - 1)
    assert mean.predicted == pytest.approx(expected, abs=0.2)
    assert mean.y == pytest.approx(np.mean(returned)) == pytest.approx(expected + 5, abs=0.3)
    assert (mean.t_low, mean.t_high) == pytest.approx(
        stats.t.interval(0.95, 2, loc=np.mean(returned), scale=stats.sem(returned)))
    assert mean.high < mean.y and not mean.inside and mean.goal == goal
    code, text = run("report", out)
    assert code == 0, text
    md = (out / "report" / "report.md").read_text()
    assert "The confirmation does NOT hold: the mean y of the 3 confirmation runs" in md
    assert "lies above the 95% prediction interval for a mean of 3 runs" in md
    assert f"the runs do {verdict} than the model predicts at the recommended settings " \
        f"(goal: {goal})" in md
    assert f"(95% t interval over the 3 seeds [{mean.t_low:.4g}, {mean.t_high:.4g}])" in md


def test_confirm_and_report_of_a_trainer_study_hold_its_tables(tmp_path):
    out = confirmed_trainer_study(tmp_path, "shifted_none", "maximize", 0.0)
    table = pd.read_csv(out / "confirm.csv")
    for _, mean in table[table.row == "mean"].iterrows():  # both points confirm
        assert mean.low <= mean.y <= mean.high and mean.inside
    code, text = run("report", out)
    assert code == 0, text
    md = (out / "report" / "report.md").read_text()
    assert md.startswith("# Study shifted_none: shifted_none:train by Design of Experiments")
    assert "The confirmation holds: the mean y of the 3 confirmation runs" in md
    assert "not the built-in DQN navigator: the report has no learning curves, baselines" in md
    assert "## 7. Trajectories" not in md and "## 8. Provenance" in md
    tables = out / "report" / "tables"
    results = pd.read_csv(tables / "results.csv")
    raw = pd.read_csv(out / "results.csv").sort_values(["std_order", "replicate"])
    assert list(results.columns) == ["std_order", "run_order", "replicate", "seed", "A", "B", "y",
                                     "other"]
    assert list(results.y) == pytest.approx(list(raw.y))
    shown = pd.read_csv(tables / "confirm.csv")
    assert list(shown.row) == (["agent"] * 3 + ["mean"]) * 2 and "y" in shown.columns
    compute = pd.read_csv(tables / "compute.csv").set_index("phase")
    walls = [json.loads((job / "state.json").read_text())["wall_time"]
             for job in (out / "jobs").iterdir()]
    assert compute.loc["training", "core_seconds"] == pytest.approx(sum(walls))
    assert not (out / "baselines.csv").exists()
    assert {p.stem for p in (out / "report" / "figures").glob("*.png")} >= {"pareto",
                                                                            "main_effects"}
