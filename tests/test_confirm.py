"""`doe confirm` on a tiny study (run once for the module), and its verdict on hand-made numbers.

The interval for the mean of N agents is checked against one computed independently from the
analysis API (the final model's standard error of the fit, its S and t); resuming, extending to
more seeds and the report's confirmation section are checked on the same study.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from doe_cli import TINY, handmade_study, run
from scipy import stats

from doe.design.spec import StudySpec
from doe.stats.verdict import Prediction, judge


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    """The tiny study, run and analysed (no confirmation yet)."""
    root = tmp_path_factory.mktemp("confirm")
    spec = root / "tiny.yaml"
    spec.write_text(yaml.safe_dump(TINY, sort_keys=False))
    code, out = run("run", spec, "--out", root / "tiny", "--jobs", "1")
    assert code == 0, out
    return root / "tiny"


@pytest.fixture(scope="module")
def confirmed(study, tmp_path_factory) -> tuple[Path, str]:
    """A copy of the study confirmed with 2 seeds, and what `doe confirm` printed."""
    folder = tmp_path_factory.mktemp("confirmed") / "tiny"
    shutil.copytree(study, folder)
    code, out = run("confirm", folder, "--seeds", "2")
    assert code == 0, out
    return folder, out


# -- the verdict, on hand-made numbers ----------------------------------------------------------

PRED = Prediction(fit=50.0, ci=(45.0, 55.0), pi=(30.0, 70.0), level=0.95, transformed=False)


def test_mean_of_n_interval_is_fit_plus_minus_t_sqrt_se2_plus_s2_over_n():
    t, se, s = stats.t.ppf(0.975, 6), 3.0, 8.0
    pred = Prediction(20.0, (20 - t * se, 20 + t * se),
                      (20 - t * math.hypot(se, s), 20 + t * math.hypot(se, s)), 0.95, False)
    for n in (1, 2, 3, 10):
        half = t * math.sqrt(se**2 + s**2 / n)
        assert pred.mean_interval(n) == pytest.approx((20 - half, 20 + half))


def test_verdict_holds_when_the_mean_is_inside_its_interval():
    # half-width for 3 agents: sqrt(5^2 + (20^2 - 5^2) / 3) = sqrt(150) = 12.247
    v = judge([52.0, 48.0, 55.0], PRED)
    assert v.interval == pytest.approx((50 - math.sqrt(150), 50 + math.sqrt(150)))
    assert v.mean == pytest.approx(155 / 3)
    assert v.holds is True and v.inside == [True, True, True]
    assert v.message().startswith("The confirmation holds: ")
    assert "51.67%" in v.message() and "[37.75, 62.25]" in v.message()
    assert "3 of 3 agents lie inside the 95% prediction interval for one agent, [30, 70]" \
        in v.message()


def test_verdict_fails_outside_even_when_every_agent_is_inside_the_one_agent_pi():
    v = judge([65.0, 66.0, 64.0], PRED)  # mean 65 > 62.25, each agent < 70
    assert v.holds is False and v.inside == [True, True, True]
    assert "does NOT hold" in v.message() and "lies above" in v.message()
    v = judge([10.0, 20.0, 31.0], PRED)
    assert v.holds is False and v.inside == [False, False, True]
    assert "lies below" in v.message() and "1 of 3 agents" in v.message()


def test_one_agent_or_a_transformed_scale_uses_the_one_agent_pi():
    assert judge([69.0], PRED).interval == (30.0, 70.0) and judge([69.0], PRED).holds
    transformed = Prediction(50.0, (45.0, 55.0), (30.0, 70.0), 0.95, True)
    assert judge([65.0, 66.0, 64.0], transformed).holds is True


def test_no_interval_means_no_verdict():
    pred = Prediction(50.0, (math.nan, math.nan), (math.nan, math.nan), 0.95, False)
    v = judge([40.0, 45.0], pred)
    assert v.holds is None
    assert v.message().startswith("The confirmation cannot be judged")


# -- doe confirm on the tiny study --------------------------------------------------------------

def test_confirm_csv_holds_every_repeat_each_agent_and_the_mean(confirmed):
    folder, _ = confirmed
    table = pd.read_csv(folder / "confirm.csv")
    assert list(table.row) == ["repeat", "repeat", "agent"] * 2 + ["mean"]
    means = []
    for k in (1, 2):
        ev = pd.read_csv(folder / "confirm" / f"agent-{k}" / "eval.csv")
        rows = table[(table.agent == k) & (table.row == "repeat")]
        assert list(rows.success_rate) == list(ev.success_rate)
        assert list(rows.successes) == list(ev.successes)
        agent = table[(table.agent == k) & (table.row == "agent")].iloc[0]
        assert agent.success_rate == pytest.approx(ev.success_rate.mean())
        assert agent.episodes == ev.episodes.sum() == 20
        means.append(agent.success_rate)
    mean = table[table.row == "mean"].iloc[0]
    assert mean.success_rate == pytest.approx(np.mean(means))
    assert mean.successes == table[table.row == "repeat"].successes.sum()


def test_intervals_match_the_final_model_of_the_analysis(confirmed):
    """The one-agent PI and the interval for a mean of 2 agents, against statsmodels OLS fitted
    here to the agents' mean success rates on the terms of the analysis' final model."""
    import statsmodels.api as sm

    folder, out = confirmed
    spec = StudySpec.load(folder / "study.yaml")
    agents = pd.read_csv(folder / "results.csv").groupby(["std_order", "seed"]).mean()
    coded = pd.DataFrame({n: (agents[n] - (f.low + f.high) / 2) / ((f.high - f.low) / 2)
                          for n, f in spec.factors.items()})
    recommended = pd.read_csv(folder / "analysis" / "recommended.csv").set_index("factor").coded
    model = pd.read_csv(folder / "analysis" / "prediction.csv").terms.iloc[0]
    terms = [] if model == "(constant)" else model.split(" + ")
    assert set(terms) <= {"a2", "a3", "a5", "a2:a3", "a2:a5", "a3:a5"}

    def columns(levels: pd.DataFrame) -> pd.DataFrame:
        x = pd.DataFrame({t: np.prod([levels[f] for f in t.split(":")], axis=0) for t in terms},
                         index=levels.index)
        return sm.add_constant(x, has_constant="add")

    ols = sm.OLS(agents.success_rate.to_numpy(), columns(coded)).fit()
    at = columns(pd.DataFrame([recommended[list(spec.factors)]]))
    frame = ols.get_prediction(at).summary_frame(alpha=0.05).iloc[0]
    t = stats.t.ppf(0.975, ols.df_resid)
    half_2 = t * math.sqrt(frame.mean_se**2 + ols.scale / 2)
    table = pd.read_csv(folder / "confirm.csv")
    agent, mean = table[table.row == "agent"].iloc[0], table[table.row == "mean"].iloc[0]
    assert (agent.low, agent.high) == pytest.approx((frame.obs_ci_lower, frame.obs_ci_upper))
    assert (mean.low, mean.high) == pytest.approx((frame["mean"] - half_2,
                                                   frame["mean"] + half_2))
    assert mean.predicted == pytest.approx(frame["mean"])
    assert mean.high - mean.low <= agent.high - agent.low  # a mean of 2 is known better
    assert bool(mean.inside) == (mean.low <= mean.success_rate <= mean.high)
    assert ("The confirmation holds" if mean.inside else "does NOT hold") in out
    assert "Wrote " in out and "confirm.csv" in out


def test_prediction_and_its_intervals_match_statsmodels_on_hand_made_results(tmp_path):
    """On results whose agents differ (the tiny study's real agents may all score 0%): the
    prediction at the recommended settings, its CI, the one-agent PI and the interval for a mean
    of 2 agents against statsmodels OLS get_prediction of the main-effects model."""
    import statsmodels.api as sm

    folder, agents = handmade_study(tmp_path)
    code, out = run("analyze", folder)
    assert code == 0, out
    prediction = Prediction.read(folder / "analysis" / "prediction.csv")
    recommended = pd.read_csv(folder / "analysis" / "recommended.csv").set_index("factor")
    y, factors = agents.y.to_numpy(float), ["a2", "a3", "a5"]
    full = sm.OLS(y, sm.add_constant(agents[factors].to_numpy(float))).fit()
    active = [bool(full.pvalues[j] < 0.05) for j in (1, 2, 3)]
    assert active == [True, True, False] == list(recommended.active[factors])
    # the final model holds the active terms; the recommendation maximizes its fit
    assert pd.read_csv(folder / "analysis" / "prediction.csv").terms.iloc[0] == "a2 + a3"
    ols = sm.OLS(y, sm.add_constant(agents[["a2", "a3"]].to_numpy(float))).fit()
    best = [float(np.sign(ols.params[1])), float(np.sign(ols.params[2]))]
    assert list(recommended.coded[factors]) == [*best, 0.0]
    frame = ols.get_prediction(np.array([[1.0, *best]])).summary_frame(alpha=0.05).iloc[0]
    assert prediction.fit == pytest.approx(frame["mean"])
    assert prediction.ci == pytest.approx((frame.mean_ci_lower, frame.mean_ci_upper))
    assert prediction.pi == pytest.approx((frame.obs_ci_lower, frame.obs_ci_upper))
    half = stats.t.ppf(0.975, ols.df_resid) * math.sqrt(frame.mean_se**2 + ols.scale / 2)
    assert prediction.mean_interval(2) == pytest.approx((frame["mean"] - half,
                                                         frame["mean"] + half))
    assert judge([frame["mean"] + 0.99 * half] * 2, prediction).holds is True
    assert judge([frame["mean"] + 1.01 * half] * 2, prediction).holds is False


def test_agents_train_at_the_recommended_levels_with_their_own_seeds(confirmed):
    folder, _ = confirmed
    spec = StudySpec.load(folder / "study.yaml")
    recommended = pd.read_csv(folder / "analysis" / "recommended.csv").set_index("factor")
    seeds = set()
    for k in (1, 2):
        config = yaml.safe_load((folder / "confirm" / f"agent-{k}" / "config.yaml").read_text())
        for name, factor in spec.factors.items():
            section, key = factor.path.split(".")
            assert config[section][key] == pytest.approx(recommended.loc[name, "value"])
        assert config["reward"]["a1"] == spec.base_config.reward.a1
        assert config["train"] == spec.base_config.train.model_dump()
        seeds.add(config["seed"])
    assert len(seeds) == 2 and not seeds & {job.seed for job in spec.jobs()}


def test_confirm_resumes_and_extends_without_retraining(confirmed, tmp_path):
    folder, _ = confirmed
    copy = tmp_path / "tiny"
    shutil.copytree(folder, copy)
    before = (copy / "confirm.csv").read_text()
    code, out = run("confirm", copy, "--seeds", "2")
    assert code == 0, out
    assert (copy / "confirm.csv").read_text() == before
    code, out = run("confirm", copy, "--seeds", "3")
    assert code == 0, out
    table = pd.read_csv(copy / "confirm.csv")
    old = pd.read_csv(folder / "confirm.csv")
    keep = ["row", "agent", "seed", "repeat", "success_rate"]
    pd.testing.assert_frame_equal(table[table.agent <= 2][keep].reset_index(drop=True),
                                  old[old.agent <= 2][keep].reset_index(drop=True))
    for k in (1, 2, 3):
        log = (copy / "confirm" / f"agent-{k}" / "job.log").read_text()
        assert log.count("starting afresh") == 1 and log.count("done in") == 1


def test_report_shows_the_confirmation_and_the_first_agents_trajectories(confirmed, tmp_path):
    folder, _ = confirmed
    copy = tmp_path / "tiny"
    shutil.copytree(folder, copy)
    code, out = run("report", copy)
    assert code == 0, out
    md = (copy / "report" / "report.md").read_text()
    table = pd.read_csv(copy / "confirm.csv")
    shown = pd.read_csv(copy / "report" / "tables" / "confirm.csv")
    assert list(shown.row) == ["agent", "agent", "mean"]
    assert list(shown.success_rate) == list(table[table.row != "repeat"].success_rate)
    mean = table[table.row == "mean"].iloc[0]
    assert f"{mean.success_rate:.4g}%" in md and f"[{mean.low:.4g}, {mean.high:.4g}]" in md
    assert "## 7. Trajectories" in md and str(copy / "confirm" / "agent-1") in md


def test_bad_input_exits_2_and_writes_nothing(study, tmp_path):
    code, out = run("confirm", study, "--seeds", "0")
    assert code == 2 and "--seeds" in out
    empty = tmp_path / "empty"
    empty.mkdir()
    shutil.copy(study / "study.yaml", empty / "study.yaml")
    code, out = run("confirm", empty)
    assert code == 2 and "results.csv" in out
    assert sorted(p.name for p in empty.iterdir()) == ["study.yaml"]
    other = tmp_path / "other"
    shutil.copytree(study, other)
    prediction = pd.read_csv(other / "analysis" / "prediction.csv")
    prediction["response"] = "mean_steps"
    prediction.to_csv(other / "analysis" / "prediction.csv", index=False)
    code, out = run("confirm", other)
    assert code == 2 and "prediction.csv" in out and "mean_steps" in out
    assert not (other / "confirm").exists() and not (other / "confirm.csv").exists()
    assert not (study / "confirm").exists()
