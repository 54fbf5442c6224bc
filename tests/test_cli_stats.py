"""`doe plan` and `doe analyze` through the CLI: files, printed summaries, and every bad input.

Bad input must exit 2 with one message naming the file and the key, and write nothing.
Commands run in-process with typer's CliRunner against doe.cli.app; an InputError escaping the
app is what doe.cli.main turns into exit status 2 (checked once with a real subprocess).
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from doe_cli import run
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"




def files_under(path: Path) -> list[Path]:
    return sorted(p for p in path.rglob("*") if p.is_file()) if path.exists() else []


# -- doe plan --------------------------------------------------------------------------------

def test_plan_writes_the_design_and_prints_the_alias_structure(tmp_path):
    code, out = run("plan", ROOT / "studies" / "paper-half.yaml", "--out", tmp_path / "half")
    assert code == 0
    design = pd.read_csv(tmp_path / "half" / "design.csv")
    names = ["a1", "a2", "a3", "a4", "a5"]
    assert list(design.columns) == \
        ["std_order", "run_order", *names, *(f"{n}_coded" for n in names)]
    coded = design[[f"{n}_coded" for n in names]].to_numpy()
    assert np.array_equal(coded[:, 4], coded[:, :4].prod(axis=1))  # E = ABCD
    assert np.array_equal(coded[:4, :2], [[-1, -1], [1, -1], [-1, 1], [1, 1]])  # Yates order
    assert (tmp_path / "half" / "study.yaml").exists()
    for text in ("resolution V", "E = ABCD", "I = ABCDE", "a3:a4:a5", "16 trainings",
                 "48,000 episodes"):
        assert text in out


def test_plan_of_robust_study_has_blocks_and_center_points(tmp_path):
    code, out = run("plan", ROOT / "studies" / "robust.yaml", "--out", tmp_path)
    assert code == 0
    design = pd.read_csv(tmp_path / "design.csv")
    assert list(design.columns[-2:]) == ["block", "center_point"]
    assert len(design) == 54 and design.center_point.sum() == 6
    assert "54" in out and "center point" in out


def test_plackett_burman_study_plans_and_analyses_main_effects(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    factors = {f"w{i}": {"low": 1, "high": 2, "path": f"reward.a{i}"} for i in range(1, 6)}
    factors["lr"] = {"low": 0.0005, "high": 0.002, "path": "dqn.lr"}
    factors["gamma"] = {"low": 0.95, "high": 0.99, "path": "dqn.gamma"}
    study = tmp_path / "pb.yaml"
    study.write_text(yaml.safe_dump({"name": "pb", "factors": factors,
                                     "design": {"type": "plackett_burman"},
                                     "base": {"eval": {"episodes": 10, "repeats": 2}}},
                                    sort_keys=False))
    code, out = run("plan", study)
    assert code == 0 and "Plackett-Burman, 8 runs" in out and "partially aliased" in out
    write_results(tmp_path / "runs" / "pb", study, {p: 10 * p for p in range(1, 9)})
    assert run("analyze", study)[0] == 0
    terms = pd.read_csv(tmp_path / "runs" / "pb" / "analysis" / "effects.csv").term
    assert list(terms) == ["Constant", *factors]  # main effects only


def test_plan_defaults_to_runs_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _ = run("plan", ROOT / "studies" / "smoke.yaml")
    assert code == 0 and (tmp_path / "runs" / "smoke" / "design.csv").exists()


VALID = {
    "name": "bad",
    "seed": 1,
    "factors": {"a1": {"low": 0.01, "high": 0.5, "path": "reward.a1"},
                "a2": {"low": 1, "high": 20, "path": "reward.a2"},
                "a3": {"low": 0.01, "high": 0.5, "path": "reward.a3"}},
    "design": {"type": "full"},
    "base": {"eval": {"episodes": 10, "repeats": 2}},
}


def edit(path: str, value):
    """A copy of VALID with the dotted key set to value (None deletes it)."""
    data = yaml.safe_load(yaml.safe_dump(VALID))
    *parents, last = path.split(".")
    node = data
    for p in parents:
        node = node.setdefault(p, {})
    if value is None:
        node.pop(last)
    else:
        node[last] = value
    return yaml.safe_dump(data, sort_keys=False)


DUPLICATE = """name: bad
factors:
  a1: {low: 0.01, high: 0.5, path: reward.a1}
  a1: {low: 1, high: 20, path: reward.a2}
"""

BAD_SPECS = [  # (yaml text, key the message must name, a word of the expectation)
    (edit("color", "red"), "color", "known key"),
    (edit("factors.a1.lo", 0.1), "factors.a1.lo", "known key"),
    (edit("factors.a1.high", None), "factors.a1.high", "required"),
    (edit("factors.a1.high", 0.01), "factors.a1", "low below high"),
    (edit("factors.a1.low", "abc"), "factors.a1.low", "number"),
    (edit("factors.a1.low", True), "factors.a1.low", "number"),
    (DUPLICATE, "line 4", "duplicate key 'a1'"),
    (edit("factors.a2.path", "reward.a1"), "factors.a2.path", "no other factor"),
    (edit("factors.a1.path", "reward.a9"), "factors.a1.path", "existing numeric config key"),
    (edit("factors.a1.path", "env.linear_speeds"), "factors.a1.path", "numeric"),
    (edit("factors.a1.path", "dqn.double"), "factors.a1.path", "numeric"),
    (edit("factors.a1.path", "seed"), "factors.a1.path", "seed"),
    (edit("factors.a1", {"low": 0, "high": 8, "path": "train.num_envs"}), "factors.a1.low",
     "accepts"),
    (edit("factors.a1", {"low": 8, "high": 9, "path": "train.num_envs"}).replace(
        "type: full", "type: full\n  center_points: 1"), "factors.a1", "center level"),
    (edit("factors.seed", {"low": 1, "high": 2, "path": "reward.a4"}), "factors.seed",
     "factor name"),
    (edit("factors.a1", 5), "factors.a1", "Factor"),
    (edit("design", {"type": "fractional", "resolution": 4}), "design.resolution", "at most 3"),
    (edit("design", {"type": "fractional", "resolution": 2}), "design.resolution", "at least 3"),
    (edit("design", {"type": "fractional", "generators": ["C = AZ"]}), "design.generators",
     "letters"),
    (edit("design", {"type": "fractional", "generators": ["C = A"]}), "design.generators",
     "two or more"),
    (edit("design", {"type": "fractional", "generators": ["B = AC", "C = AB"]}),
     "design.generators", "basic factors"),
    (edit("design", {"type": "fractional", "resolution": 3, "generators": ["C = AB"]}),
     "design", "exactly one"),
    (edit("design", {"type": "fractional"}), "design", "exactly one"),
    (edit("design", {"type": "full", "resolution": 3}), "design.resolution", "only with type"),
    (edit("design", {"type": "taguchi"}), "design.type", "full"),
    (edit("design.center_points", -1), "design.center_points", "greater than or equal to 0"),
    (edit("design.replicates", 0), "design.replicates", "greater than 0"),
    (edit("design.replicates", 1.5), "design.replicates", "integer"),
    (edit("design.blocks", True), "design.blocks", "replicates of 2"),
    (edit("base.dqn", {"lrr": 0.1}), "base.dqn.lrr", "Extra inputs"),
    (edit("base.dqn", {"lr": -1}), "base.dqn.lr", "greater than 0"),
    (edit("base.seed", 3), "base.seed", "top-level seed"),
    (edit("base.scenario", {"train": "nowhere"}), "base.scenario.train", "scenario"),
    (edit("analysis", {"alpha": 1.5}), "analysis.alpha", "less than 1"),
    (edit("analysis", {"transform": "log"}), "analysis.transform", "logit"),
    (edit("seed", -1), "seed", "greater than or equal to 0"),
    (edit("name", "a/b"), "name", "folder-safe"),
    (edit("name", None), "name", "required"),
    (edit("factors", {"a1": VALID["factors"]["a1"]}), "factors", "at least two"),
    ("name: bad\nfactors: [a1\n", "line 3", "valid YAML"),
    ("- just\n- a list\n", None, "mapping"),
]


@pytest.mark.parametrize("text, key, expected", BAD_SPECS,
                         ids=[f"{c[1]}-{c[2]}" for c in BAD_SPECS])
def test_bad_spec_exits_2_naming_file_and_key_and_writes_nothing(tmp_path, text, key, expected):
    spec = tmp_path / "study.yaml"
    spec.write_text(text)
    out = tmp_path / "out"
    code, message = run("plan", spec, "--out", out)
    assert code == 2
    assert message.startswith(f"{spec}: ") and "\n" not in message
    if key is not None:
        assert f": {key}: " in message
    assert expected in message
    assert files_under(out) == []


def test_missing_study_file_exits_2(tmp_path):
    code, message = run("plan", tmp_path / "nope.yaml", "--out", tmp_path / "out")
    assert code == 2 and "nope.yaml" in message and not (tmp_path / "out").exists()


def test_real_process_exits_2_with_one_line_on_stderr(tmp_path):
    spec = tmp_path / "study.yaml"
    spec.write_text(edit("factors.a1.high", 0.01))
    proc = subprocess.run([sys.executable, "-m", "doe.cli", "plan", str(spec), "--out",
                           str(tmp_path / "out")], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "factors.a1" in proc.stderr and str(spec) in proc.stderr
    assert not (tmp_path / "out").exists()


# -- doe analyze -------------------------------------------------------------------------------

ANALYSIS_FILES = {"effects.csv", "anova.csv", "model_summary.csv", "recommended.csv",
                  "prediction.csv"} | {f"{plot}.{fmt}" for plot in (
                      "normal", "half_normal", "pareto", "main_effects", "interactions",
                      "residuals") for fmt in ("png", "pdf", "svg")}


def test_analyze_a_published_csv(tmp_path):
    csv = tmp_path / "filtration.csv"
    csv.write_bytes((DATA / "montgomery_6_2_filtration.csv").read_bytes())
    code, out = run("analyze", csv, "--factors", "A,B,C,D", "--response", "rate")
    assert code == 0
    folder = tmp_path / "analysis"
    assert {p.name for p in folder.iterdir()} == ANALYSIS_FILES | {"lenth.csv"}
    effects = pd.read_csv(folder / "effects.csv")
    assert list(effects.columns) == ["term", "effect", "coef", "se_coef", "t_value", "p_value"]
    assert list(pd.read_csv(folder / "anova.csv").columns) == \
        ["source", "df", "adj_ss", "adj_ms", "f_value", "p_value"]
    assert list(pd.read_csv(folder / "model_summary.csv").columns) == \
        ["s", "r_sq", "r_sq_adj", "r_sq_pred"]
    assert list(pd.read_csv(folder / "lenth.csv").columns) == ["pse", "me", "sme", "alpha"]
    rec = pd.read_csv(folder / "recommended.csv")
    assert list(rec.columns)[:4] == ["factor", "value", "coded", "active"]
    for png in folder.glob("*.png"):
        with Image.open(png) as img:
            assert img.format == "PNG" and img.size[0] > 300
    for text in ("Lenth", "A:C", "Recommended settings", "Predicted rate"):
        assert text in out


def test_analyze_replicate_columns_with_out(tmp_path):
    code, out = run("analyze", DATA / "montgomery_6_1_plasma_etch.csv", "--factors",
                    "gap,flow,power", "--replicates", "rep1,rep2", "--out", tmp_path, "--reduce")
    assert code == 0
    names = {p.name for p in (tmp_path / "analysis").iterdir()}
    assert names == ANALYSIS_FILES  # replicated: no lenth.csv
    anova = pd.read_csv(tmp_path / "analysis" / "anova.csv").set_index("source")
    assert anova.loc["Error", "df"] == 12


def write_results(folder: Path, study: Path, rates: dict[int, float]) -> None:
    """results.csv of a planned study: one agent per job, two repeats, given success rates."""
    from doe.design.spec import StudySpec
    from doe.run.jobs import study_jobs

    spec = StudySpec.load(study)
    rows = []
    for job in study_jobs(spec):
        for repeat in range(2):
            succ = int(rates[job.point] + repeat)
            rows.append({"std_order": job.std_order, "run_order": job.run_order, **job.levels,
                         "seed": job.seed, "repeat": repeat, "episodes": 100, "successes": succ,
                         "collisions": 100 - succ, "timeouts": 0, "success_rate": succ})
    folder.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(rows).to_csv(folder / "results.csv", index=False)


def test_analyze_study_yaml_and_study_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    study = ROOT / "studies" / "smoke.yaml"
    assert run("plan", study)[0] == 0
    write_results(tmp_path / "runs" / "smoke", study, {1: 20, 2: 70, 3: 30, 4: 80})
    code, out = run("analyze", study)
    assert code == 0 and "pseudo-replication" in out
    folder = tmp_path / "runs" / "smoke" / "analysis"
    effects = pd.read_csv(folder / "effects.csv").set_index("term")
    assert effects.loc["a2", "effect"] == pytest.approx(50)  # (70 + 80 - 20 - 30) / 2
    assert {"glm.csv", "variance.csv", "lenth.csv"} <= {p.name for p in folder.iterdir()}
    code, _ = run("analyze", tmp_path / "runs" / "smoke", "--out", tmp_path / "again",
                  "--transform", "logit")
    assert code == 0 and (tmp_path / "again" / "analysis" / "effects.csv").exists()
    # a study planned and run with --out is analysed as its folder; --out is where analysis/ goes
    assert run("plan", study, "--out", tmp_path / "elsewhere")[0] == 0
    write_results(tmp_path / "elsewhere", study, {1: 20, 2: 70, 3: 30, 4: 80})
    assert run("analyze", tmp_path / "elsewhere")[0] == 0
    assert (tmp_path / "elsewhere" / "analysis" / "anova.csv").exists()
    assert run("analyze", study, "--out", tmp_path / "third")[0] == 0
    third = pd.read_csv(tmp_path / "third" / "analysis" / "effects.csv").set_index("term")
    assert third.loc["a2", "effect"] == pytest.approx(50)  # read from runs/smoke


def test_analyze_plain_results_csv_takes_factors_from_its_layout(tmp_path):
    study = ROOT / "studies" / "smoke.yaml"
    write_results(tmp_path, study, {1: 20, 2: 70, 3: 30, 4: 80})
    code, _ = run("analyze", tmp_path / "results.csv")
    assert code == 0
    rec = pd.read_csv(tmp_path / "analysis" / "recommended.csv")
    assert list(rec.factor) == ["a2", "a3", "a5"]


FILTRATION = pd.read_csv(DATA / "montgomery_6_2_filtration.csv")

COUNTS = FILTRATION.assign(episodes=100, successes=FILTRATION.rate.clip(0, 100).round().astype(int))
COUNTS = COUNTS.assign(success_rate=COUNTS.successes.astype(float))
ABCD = ["--factors", "A,B,C,D"]

BAD_CSVS = [  # (table, extra args, key the message must name, a word of the expectation)
    (pd.concat([FILTRATION, FILTRATION[["A"]]], axis=1), [*ABCD, "--response", "rate"], "A",
     "appear once"),
    (FILTRATION.assign(rate=FILTRATION.rate.where(FILTRATION.index != 3, np.nan)),
     [*ABCD, "--response", "rate"], "rate", "holds an empty cell"),
    (COUNTS.assign(successes=COUNTS.successes.where(COUNTS.index != 2, 150)), ABCD, "successes",
     "between 0 and episodes"),
    (COUNTS.assign(success_rate=COUNTS.success_rate.where(COUNTS.index != 4, 12.5)), ABCD,
     "success_rate", "100 x successes / episodes"),
    (FILTRATION, [*ABCD, "--response", "rate", "--max-order", "5"], "--max-order",
     "at most the number of factors, 4"),
    (FILTRATION, [*ABCD, "--response", "rate", "--goal", "best"], "--goal", "minimize"),
    (FILTRATION, ["--factors", "A,B,C,X"], "X", "column named"),
    (FILTRATION, ["--factors", "A,B,C,D"], "success_rate", "column named"),
    (FILTRATION, ["--factors", "A,B,C,D", "--response", "nope"], "nope", "column named"),
    (FILTRATION.assign(rate=FILTRATION.rate.astype(object).where(FILTRATION.index != 3, "n/a")),
     ["--factors", "A,B,C,D", "--response", "rate"], "rate", "number in every row"),
    (FILTRATION.assign(A=FILTRATION.A.where(FILTRATION.index != 5, 0.5)),
     ["--factors", "A,B,C,D", "--response", "rate"], "A", "exactly two levels"),
    (FILTRATION.assign(A=FILTRATION.A.where(FILTRATION.index != 5, 0)),
     ["--factors", "A,B,C,D", "--response", "rate"], "A", "center-point rows"),
    (FILTRATION.iloc[[0, 6, 9, 15]], ["--factors", "A,B,C,D", "--response", "rate"], "rows",
     "at least 5"),
    (FILTRATION, ["--response", "rate"], "--factors", "factor columns"),
    (FILTRATION, ["--factors", "A,A,B", "--response", "rate"], "--factors", "distinct"),
    (FILTRATION, ["--factors", "A,B,C,D", "--response", "rate", "--replicates", "rate"],
     "--replicates", "not both"),
    (FILTRATION, ["--factors", "A,B,C,D", "--response", "rate", "--transform", "log"],
     "--transform", "logit"),
    (FILTRATION, ["--factors", "A,B,C,D", "--response", "rate", "--transform", "logit"],
     "rate", "proportions"),
    (FILTRATION, ["--factors", "A,B,C,D", "--response", "rate", "--alpha", "2"], "--alpha",
     "between"),
    (FILTRATION, ["--factors", "A,B,C,D", "--response", "rate", "--max-order", "0"],
     "--max-order", "positive"),
]


@pytest.mark.parametrize("table, args, key, expected", BAD_CSVS,
                         ids=[f"{c[2]}-{c[3]}" for c in BAD_CSVS])
def test_bad_csv_exits_2_naming_file_and_key_and_writes_nothing(tmp_path, table, args, key,
                                                                expected):
    csv = tmp_path / "data.csv"
    table.to_csv(csv, index=False)
    code, message = run("analyze", csv, *args)
    assert code == 2 and "\n" not in message
    assert key in message and expected in message
    if not key.startswith("--"):
        assert message.startswith(f"{csv}: {key}: ")
    assert files_under(tmp_path) == [csv]


def test_ctrl_c_during_the_analysis_keeps_the_previous_one_whole_and_says_so(tmp_path,
                                                                            monkeypatch):
    import doe.stats.plots

    csv = tmp_path / "data.csv"
    COUNTS.to_csv(csv, index=False)
    assert run("analyze", csv, *ABCD)[0] == 0
    before = {p.name: p.read_bytes() for p in (tmp_path / "analysis").iterdir()}

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(doe.stats.plots, "save_plots", interrupted)
    for goal, kept in (("minimize", "the previous complete analysis is left as it was"),):
        with pytest.raises(KeyboardInterrupt, match=kept):
            from doe.cli.stats import analyze_command
            analyze_command(csv, None, "A,B,C,D", None, None, None, None, None, None, goal,
                            None)
    assert {p.name: p.read_bytes() for p in (tmp_path / "analysis").iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["analysis", "data.csv"]
    other = tmp_path / "fresh"
    other.mkdir()
    COUNTS.to_csv(other / "data.csv", index=False)
    with pytest.raises(KeyboardInterrupt, match="no analysis was written"):
        analyze_command(other / "data.csv", None, "A,B,C,D", None, None, None, None, None, None,
                        None, None)
    assert sorted(p.name for p in other.iterdir()) == ["data.csv"]


def test_analyze_errors_for_studies(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    study = ROOT / "studies" / "smoke.yaml"
    code, message = run("analyze", study)  # not run yet
    assert code == 2 and "results.csv" in message and "doe run" in message
    write_results(tmp_path / "runs" / "smoke", study, {1: 20, 2: 70, 3: 30, 4: 80})
    code, message = run("analyze", study, "--replicates", "a,b")
    assert code == 2 and "--replicates" in message
    code, message = run("analyze", study, "--factors", "a1")
    assert code == 2 and "--factors" in message and "a1" in message
    assert not (tmp_path / "runs" / "smoke" / "analysis").exists()
