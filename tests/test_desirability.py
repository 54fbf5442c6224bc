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


def responses_study(tmp_path):
    """The handmade tiny study with a second response, cost = 10 + 4 x (coded a2) + 0.5 x
    (coded a3) + small agent noise: success wants a2 high, cost wants it low."""
    path, agents = handmade_study(tmp_path)
    folder = StudyFolder(path)
    table = folder.read_results()
    noise = {s: 0.1 * ((i % 3) - 1) for i, s in enumerate(agents.seed)}
    coded = agents.set_index("seed")
    table["cost"] = [10 + 4 * coded.loc[s, "a2"] + 0.5 * coded.loc[s, "a3"] + noise[s]
                     for s in table.seed]
    folder.write_results(table)
    spec_file = tmp_path / "tiny.yaml"
    data = yaml.safe_load(spec_file.read_text())
    data["analysis"] = {"responses": [
        {"name": "success_rate", "goal": "maximize", "lower": 20, "upper": 85},
        {"name": "cost", "goal": "minimize", "lower": 6, "upper": 14, "importance": 2}]}
    folder.study_file.write_text(yaml.safe_dump(data, sort_keys=False))
    return folder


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
