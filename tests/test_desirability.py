"""Composite desirability (Derringer-Suich, as Minitab's Response Optimizer): individual and
composite values against hand computation, Minitab's behaviour outside the bounds, the search
against a brute-force grid, and bad response lists refused with one message."""

from __future__ import annotations

import itertools
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
import yaml
from doe_cli import handmade_study, run

from doe.design.responses import Response
from doe.design.spec import StudySpec
from doe.run.folder import StudyFolder
from doe.run.jobs import study_jobs
from doe.stats.analysis import analyze
from doe.stats.dataset import load_dataset
from doe.stats.desirability import composite, individual, optimize
from navdoe.errors import InputError

SUCCESS = Response(name="success_rate", goal="maximize", lower=50, upper=100)
COST = Response(name="cost", goal="minimize", lower=0, upper=20, weight=2, importance=3)
TIME = Response(name="time", goal="target", lower=10, target=15, upper=30)


def test_individual_and_composite_desirability_by_hand():
    # success 80%: d1 = (80 - 50) / (100 - 50) = 0.6
    # cost 5: d2 = ((20 - 5) / (20 - 0))^2 = 0.75^2 = 0.5625
    # D = (0.6^1 x 0.5625^3)^(1 / (1 + 3)) = 0.106787109375^(1/4) = 0.57164934...
    d1, d2 = float(individual(80, SUCCESS)), float(individual(5, COST))
    assert d1 == pytest.approx(0.6) and d2 == pytest.approx(0.5625)
    assert float(composite([d1, d2], [1, 3])) == pytest.approx(0.5716493416739415)
    # target: 12.5 is half way from 10 to 15; 20 is two thirds of the way from 30 back to 15
    assert individual([10, 12.5, 15, 20, 30], TIME) == pytest.approx([0, 0.5, 1, 2 / 3, 0])


def test_outside_its_bounds_a_response_is_0_or_1_as_in_minitab():
    assert individual([40, 49.9, 100, 120], SUCCESS) == pytest.approx([0, 0, 1, 1])
    assert individual([-3, 0, 20, 25], COST) == pytest.approx([1, 1, 0, 0])
    assert individual([5, 9.99, 30.01, 40], TIME) == pytest.approx([0, 0, 0, 0])
    # one response at d = 0 makes the composite 0, whatever the others
    assert float(composite([1.0, 0.0, 0.9], [1, 1, 1])) == 0.0


def two_response_study(tmp_path, name, value, second):
    """The handmade tiny study with a second response column ``name``: agent k's value is
    ``value(coded a2, coded a3, k)``; its desirability ``second`` (goal, bounds, ...) listed
    after success_rate's."""
    path, agents = handmade_study(tmp_path)
    folder = StudyFolder(path)
    table = folder.read_results()
    k = {s: i for i, s in enumerate(agents.seed)}
    coded = agents.set_index("seed")
    table[name] = [value(coded.loc[s, "a2"], coded.loc[s, "a3"], k[s]) for s in table.seed]
    folder.write_results(table)
    data = yaml.safe_load((tmp_path / "tiny.yaml").read_text())
    data["analysis"] = {"responses": [
        {"name": "success_rate", "goal": "maximize", "lower": 20, "upper": 85},
        {"name": name, **second}]}
    folder.study_file.write_text(yaml.safe_dump(data, sort_keys=False))
    return folder


def responses_study(tmp_path):
    """The study with a cost = 10 + 4 x (coded a2) + 0.5 x (coded a3) + small agent noise:
    success wants a2 high, cost wants it low."""
    return two_response_study(
        tmp_path, "cost", lambda a2, a3, k: 10 + 4 * a2 + 0.5 * a3 + 0.1 * ((k % 3) - 1),
        {"goal": "minimize", "lower": 6, "upper": 14, "importance": 2})


def test_desirability_maximizes_D_over_the_region_as_a_grid_search_does(tmp_path):
    folder = responses_study(tmp_path)
    code, text = run("analyze", folder.path)
    assert code == 0, text
    assert "desirability" in text.lower()
    for name in ("success_rate", "cost"):
        prediction = pd.read_csv(folder.analysis_dir / "responses" / name / "prediction.csv")
        assert prediction.response.iloc[0] == name
    row = pd.read_csv(folder.analysis_dir / "desirability.csv").iloc[0]
    spec = StudySpec.load(folder.study_file)
    responses = spec.analysis.responses
    # D is the composite of the d's of the predictions written beside it
    d = [float(individual(row[f"{r.name}_fit"], r)) for r in responses]
    assert d == pytest.approx([row.success_rate_d, row.cost_d])
    assert row.D == pytest.approx(float(composite(d, [1, 2])))
    assert 0 < row.D < 1 and -1 < row.a2_coded < 1  # a compromise inside the region
    assert row.a5_coded == 0
    for r in ("success_rate", "cost"):
        assert row[f"{r}_pi_low"] <= row[f"{r}_ci_low"] <= row[f"{r}_fit"] <= \
            row[f"{r}_ci_high"] <= row[f"{r}_pi_high"]
    # brute force: D on a grid over the box, from the same fitted models
    analyses = [analyze(load_dataset(folder.results_file, spec, response=r.name),
                        spec.analysis.model_copy(update={"responses": None}))
                for r in responses]
    grid = np.linspace(-1, 1, 21)
    assert [a.active_factors() for a in analyses] == [[0, 1], [0, 1]]  # a5 stays at 0
    best = max(float(composite([individual(a.predictor(np.array([*p, 0.0])).fit, r)
                                for a, r in zip(analyses, responses)], [1, 2]))
               for p in itertools.product(grid, grid))
    assert best - 1e-9 <= row.D <= best + 0.02
    assert row.a2 == pytest.approx(1 + (row.a2_coded + 1) / 2 * 19)  # actual from coded


def test_with_no_active_factor_the_optimum_is_the_centre():
    # a model with no active factor predicts the same everywhere: D is its d, at mid-range
    flat = lambda point: SimpleNamespace(fit=80.0)  # noqa: E731
    best = optimize([flat, flat], [SUCCESS, SUCCESS], k=3, active=[])
    assert best.coded.tolist() == [0.0, 0.0, 0.0] and best.D == pytest.approx(0.6)


def test_an_unknown_response_exits_2_naming_the_key_and_the_columns(tmp_path):
    folder = responses_study(tmp_path)
    data = yaml.safe_load(folder.study_file.read_text())
    data["analysis"]["responses"][1]["name"] = "costs"
    folder.study_file.write_text(yaml.safe_dump(data, sort_keys=False))
    before = sorted(p.name for p in folder.path.iterdir())
    code, text = run("analyze", folder.path)
    assert code == 2 and "analysis.responses.1.name" in text, text
    assert "'costs'" in text and "success_rate" in text and "cost" in text
    assert sorted(p.name for p in folder.path.iterdir()) == before  # nothing written


@pytest.mark.parametrize(("change", "key", "message"), [
    ({"target": 3}, "analysis.responses.0", "a target exactly with goal: target"),
    ({"lower": 100, "upper": 50}, "analysis.responses.0", "lower below upper"),
    ({"goal": "target", "target": 120}, "analysis.responses.0", "lower < target < upper"),
    ({"weight": 0}, "analysis.responses.0.weight", "greater than or equal to 0.1"),
    ({"shape": 2}, "analysis.responses.0.shape", "one of name, goal, lower, upper, target"),
])
def test_a_bad_response_goal_is_refused_naming_its_key(change, key, message):
    base = {"name": "s", "factors": {"a2": {"low": 1, "high": 20, "path": "reward.a2"},
                                     "a3": {"low": 0.01, "high": 0.5, "path": "reward.a3"}},
            "analysis": {"responses": [{**SUCCESS.model_dump(exclude_none=True), **change}]}}
    with pytest.raises(InputError) as err:
        StudySpec.from_yaml(yaml.safe_dump(base), source="s.yaml")
    assert err.value.key == key and message in err.value.expected, str(err.value)


def test_a_response_listed_twice_is_refused():
    twice = [SUCCESS.model_dump(exclude_none=True)] * 2
    base = {"name": "s", "factors": {"a2": {"low": 1, "high": 20, "path": "reward.a2"},
                                     "a3": {"low": 0.01, "high": 0.5, "path": "reward.a3"}},
            "analysis": {"responses": twice}}
    with pytest.raises(InputError, match="analysis.responses.1.name.*listed once"):
        StudySpec.from_yaml(yaml.safe_dump(base), source="s.yaml")


def clearance_study(tmp_path):
    """The study with a response a trained agent also gives, its mean_min_clearance (m) = 0.2 -
    0.05 x (coded a2) + small agent noise: success wants a2 high, clearance low."""
    return two_response_study(
        tmp_path, "mean_min_clearance", lambda a2, a3, k: 0.2 - 0.05 * a2 + 0.002 * (k % 3),
        {"goal": "maximize", "lower": 0.1, "upper": 0.3})


def test_confirm_desirability_trains_at_the_optimum_and_judges_every_response(tmp_path):
    folder = clearance_study(tmp_path)
    code, text = run("analyze", folder.path)
    assert code == 0, text
    row = pd.read_csv(folder.analysis_dir / "desirability.csv").iloc[0]
    assert -1 < row.a2_coded < 1  # a compromise between the design's levels
    # each response's prediction at the optimum joins its prediction.csv, as desirability.csv
    # gives it
    for where, name in ((folder.analysis_dir, "success_rate"),
                        (folder.analysis_dir / "responses" / "mean_min_clearance",
                         "mean_min_clearance")):
        at = pd.read_csv(where / "prediction.csv").set_index("point").loc["desirability"]
        assert at.response == name and at.fit == pytest.approx(row[f"{name}_fit"])
        assert (at.pi_low, at.pi_high) == pytest.approx((row[f"{name}_pi_low"],
                                                         row[f"{name}_pi_high"]))
    code, text = run("confirm", folder.path, "--seeds", "2", "--desirability")
    assert code == 0, text
    assert "settings of the largest composite desirability" in text, text
    spec = StudySpec.load(folder.study_file)
    seeds = set()
    for k in (1, 2):
        agent = folder.path / "confirm" / f"desirable-{k}"
        config = yaml.safe_load((agent / "config.yaml").read_text())
        assert config["reward"]["a2"] == pytest.approx(row.a2)  # not a design level
        assert config["reward"]["a3"] == pytest.approx(row.a3)
        seeds.add(config["seed"])
    others = {int(yaml.safe_load((folder.path / "confirm" / f"{p}-{k}" / "config.yaml")
                                 .read_text())["seed"])
              for p in ("agent", "best") for k in (1, 2)
              if (folder.path / "confirm" / f"{p}-{k}").is_dir()}
    assert len(seeds) == 2 and not seeds & (others | {job.seed for job in study_jobs(spec)})
    confirmed = pd.read_csv(folder.path / "confirm.csv")
    assert "desirability" in set(confirmed.point)
    table = pd.read_csv(folder.path / "confirm_desirability.csv")
    assert set(table.response) == {"mean_min_clearance"}
    agents = table[table.row == "agent"].set_index("agent")
    for k in (1, 2):  # each agent's clearance: the mean over its evaluation repeats
        evaluation = pd.read_csv(folder.path / "confirm" / f"desirable-{k}" / "eval.csv")
        assert agents.loc[k, "mean_min_clearance"] == pytest.approx(
            evaluation.mean_min_clearance.mean())
        assert agents.loc[k, "predicted"] == pytest.approx(row.mean_min_clearance_fit)
    mean = table[table.row == "mean"].iloc[0]
    assert mean.mean_min_clearance == pytest.approx(agents.mean_min_clearance.mean())
    code, text = run("report", folder.path)
    assert code == 0, text
    report = (folder.path / "report" / "report.md").read_text()
    assert "composite desirability's optimum: mean_min_clearance" in report
    # the other response's own analysis: clearance = 0.2 - 0.05 x (coded a2), effect -0.1
    assert "### 4.1 The other responses of the composite desirability" in report
    line = next(ln for ln in report.splitlines() if ln.startswith("**mean_min_clearance**"))
    effect = float(line.split("a2 (")[1].split(")")[0])
    assert effect == pytest.approx(-0.1, abs=0.005)  # the agent noise moves it a little
    effects = pd.read_csv(folder.path / "report" / "tables" / "mean_min_clearance_effects.csv")
    assert "a2" in set(effects.term)
    code, text = run("confirm", folder.path, "--seeds", "2")  # without: its table goes
    assert code == 0, text
    assert not (folder.path / "confirm_desirability.csv").exists()
    assert "desirability" not in set(pd.read_csv(folder.path / "confirm.csv").point)


def test_confirm_desirability_without_responses_exits_2_naming_the_file(tmp_path):
    path, _ = handmade_study(tmp_path)
    code, text = run("analyze", path)
    assert code == 0, text
    code, text = run("confirm", path, "--desirability")
    assert code == 2 and "prediction.csv" in text and "analysis.responses" in text, text
    assert not (path / "confirm").exists() and not (path / "confirm.csv").exists()


def test_an_optimum_at_the_recommendation_is_confirmed_by_its_agents(tmp_path):
    # the clearance rises with a2 as success does: D is largest at the recommended corner
    folder = two_response_study(
        tmp_path, "mean_min_clearance", lambda a2, a3, k: 0.2 + 0.05 * a2 + 0.002 * (k % 3),
        {"goal": "maximize", "lower": 0.1, "upper": 0.3})
    code, text = run("analyze", folder.path)
    assert code == 0, text
    row = pd.read_csv(folder.analysis_dir / "desirability.csv").iloc[0]
    recommended = pd.read_csv(folder.analysis_dir / "recommended.csv").set_index("factor")
    assert [row[f"{f}_coded"] for f in recommended.index] == list(recommended.coded)
    code, text = run("confirm", folder.path, "--seeds", "2", "--desirability")
    assert code == 0, text
    assert "optimum is the recommended point" in text, text
    assert not (folder.path / "confirm" / "desirable-1").exists()  # no agents of its own
    table = pd.read_csv(folder.path / "confirm_desirability.csv")
    agents = table[table.row == "agent"].set_index("agent")
    for k in (1, 2):  # the recommendation's agents, judged on the clearance
        evaluation = pd.read_csv(folder.path / "confirm" / f"agent-{k}" / "eval.csv")
        assert agents.loc[k, "mean_min_clearance"] == pytest.approx(
            evaluation.mean_min_clearance.mean())
