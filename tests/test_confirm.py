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
from doe.run.jobs import study_jobs
from doe.stats.prediction import BEST_OBSERVED, RECOMMENDED, Prediction
from doe.stats.verdict import judge, mean_interval, read_predictions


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

def ols_prediction(fit: float, ci_half: float, pi_half: float, df: float = 10,
                   link: str = "none") -> Prediction:
    """A prediction on a linear scale with the given CI and PI half-widths there."""
    t = stats.t.ppf(0.975, df)
    se = ci_half / t
    return Prediction(RECOMMENDED, "success_rate", "success_rate", "OLS", link, True, fit, se,
                      (pi_half / t) ** 2 - se**2, df, 0.95, False, "a")


PRED = ols_prediction(50.0, 5.0, 20.0)


def test_mean_of_n_interval_is_fit_plus_minus_t_sqrt_se2_plus_s2_over_n():
    t, se, s = stats.t.ppf(0.975, 6), 3.0, 8.0
    pred = ols_prediction(20.0, t * se, t * math.hypot(se, s), df=6)
    for n in (1, 2, 3, 10):
        half = t * math.sqrt(se**2 + s**2 / n)
        assert pred.mean_interval(n) == pytest.approx((20 - half, 20 + half))


def beta_prediction(fit_logit: float, se: float, spread: float, df: float = 20) -> Prediction:
    """A quasi-binomial GLM's prediction: one agent's rate has variance spread x mu (1 - mu)
    (spread = phi / episodes), written as the model's logit-scale unit variance."""
    mu = 1 / (1 + math.exp(-fit_logit))
    return Prediction(RECOMMENDED, "success_rate", "logit(success_rate)", "binomial GLM",
                      "logit", True, fit_logit, se, spread / (mu * (1 - mu)), df, 0.95, False,
                      "a", new_unit="beta")


def simulated_interval(fit_logit, se, spread, df, n, draws=400_000, seed=0):
    """Monte Carlo of the model behind a beta interval: the fit's logit drawn with its t
    uncertainty, then n agents' rates, each a beta of mean mu and variance spread mu (1 - mu)
    (beta-binomial moments); the 2.5 and 97.5 % quantiles of their mean, in percent."""
    rng = np.random.default_rng(seed)
    mu = 1 / (1 + np.exp(-(fit_logit + se * rng.standard_t(df, draws))))
    c = 1 / spread - 1
    rates = rng.beta(mu[:, None] * c, (1 - mu[:, None]) * c, size=(draws, n)).mean(axis=1)
    return tuple(100 * np.quantile(rates, [0.025, 0.975]))


@pytest.mark.parametrize("fit_logit, se, spread, of_three", [
    (0.5, 0.3, 0.05, 0.5),   # mid-range
    (2.0, 0.5, 0.2, 1.0),    # 88 %, strongly overdispersed
    (4.9, 1.4, 0.427, 2.0),  # 99.3 %, phi = 85 over 200 episodes: the default study's optimum
])
def test_a_glm_agent_interval_is_the_beta_mixture_a_simulation_of_its_model_gives(
        fit_logit, se, spread, of_three):
    pred = beta_prediction(fit_logit, se, spread)
    # (the simulation's 2.5 % quantile has a Monte Carlo error near 0.1 point in the long tail)
    assert pred.pi == pytest.approx(simulated_interval(fit_logit, se, spread, 20, 1,
                                                       draws=2_000_000), abs=0.4)
    low, high = pred.mean_interval(1)
    assert 0 <= low < pred.fit < high <= 100
    # the mean of 3 agents: the beta of the mean's two moments, an approximation of the
    # simulated mean of 3 (within 2 points in the long tail of a rate near 100 %)
    assert pred.mean_interval(3) == pytest.approx(
        simulated_interval(fit_logit, se, spread, 20, 3), abs=of_three)
    assert pred.mean_interval(3)[0] > pred.pi[0]


def test_near_100_percent_a_glm_agent_interval_is_informative():
    # the delta method's logit-normal interval of the same model spans 0.002-100 %
    pred = beta_prediction(4.9, 0.0001, 0.427, df=84)
    logit_normal = ols_prediction(4.9, 0.0001 * stats.t.ppf(0.975, 84),
                                  stats.t.ppf(0.975, 84) * math.sqrt(pred.unit_var_scale),
                                  df=84, link="logit")
    assert logit_normal.pi[0] < 0.01
    assert pred.pi[0] > 90 and pred.pi[1] == pytest.approx(100)
    # an overdispersion no beta has (variance above mu (1 - mu)): the whole range
    assert beta_prediction(2.0, 0.1, 1.2).pi == (0.0, 100.0)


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
    assert "better than the model predicts" in v.message()
    assert "worse than" in judge([65.0, 66.0, 64.0], PRED, goal="minimize").message()
    v = judge([10.0, 20.0, 31.0], PRED)
    assert v.holds is False and v.inside == [False, False, True]
    assert "lies below" in v.message() and "1 of 3 agents" in v.message()


def test_a_logit_scale_interval_is_computed_there_and_stays_inside_0_100():
    pred = ols_prediction(3.0, 0.5, 2.5, link="logit")  # logit 3: 95.3 %
    t = stats.t.ppf(0.975, 10)
    se, v = 0.5 / t, (2.5 / t) ** 2 - (0.5 / t) ** 2
    expit = lambda x: 100 / (1 + math.exp(-x))  # noqa: E731
    half = t * math.sqrt(se**2 + v / 3)
    assert pred.mean_interval(3) == pytest.approx((expit(3 - half), expit(3 + half)))
    assert pred.fit == pytest.approx(expit(3)) and 0 < pred.pi[0] < pred.pi[1] < 100


def test_the_agents_mean_interval_of_a_rate_is_the_logit_t_interval_inside_0_100():
    values = [97.4, 97.1, 94.2]  # TPE's agents in BENCHMARKS: the plain t interval ends at 100.6
    m, sem, t = np.mean(values) / 100, stats.sem(values) / 100, stats.t.ppf(0.975, 2)
    assert m * 100 + t * sem * 100 > 100
    # quasi-binomial: Pearson dispersion sum((p - m)^2 / (m (1 - m))) / (n - 1), so the logit's
    # standard error is sem / (m (1 - m)) whatever the (common) episode count
    half = t * sem / (m * (1 - m))
    eta = math.log(m / (1 - m))
    expected = (100 / (1 + math.exp(-(eta - half))), 100 / (1 + math.exp(-(eta + half))))
    assert mean_interval(values, 0.95, rate=True) == pytest.approx(expected, rel=1e-9)
    assert 0 < expected[0] < m * 100 < expected[1] < 100
    assert mean_interval(values, 0.95, rate=False) == pytest.approx(
        (m * 100 - t * sem * 100, m * 100 + t * sem * 100))
    assert mean_interval([100.0, 100.0], 0.95, rate=True) == (100.0, 100.0)
    assert all(math.isnan(x) for x in mean_interval([80.0], 0.95, rate=True))
    v = judge(values, ols_prediction(95.0, 2.0, 6.0, link="none"))
    assert v.spread == pytest.approx(expected)
    assert "95% logit t interval over the 3 seeds [88.39, 98.85]" in v.message()


def test_no_interval_or_a_constant_response_means_no_verdict():
    pred = ols_prediction(50.0, math.nan, math.nan)
    v = judge([40.0, 45.0], pred)
    assert v.holds is None
    assert v.message().startswith("The confirmation cannot be judged")
    flat = Prediction(RECOMMENDED, "success_rate", "success_rate", "constant", "none", True,
                      0.0, math.nan, math.nan, 3, 0.95, True, "(constant)")
    v = judge([0.0, 0.0], flat)
    assert v.holds is None and "cannot be judged" in v.message() and "0% in every run" in \
        v.message() and "NOT" not in v.message()


# -- doe confirm on the tiny study --------------------------------------------------------------

def test_confirm_csv_holds_every_repeat_each_agent_and_the_mean(confirmed):
    folder, _ = confirmed
    every = pd.read_csv(folder / "confirm.csv")
    assert set(every.point) <= {RECOMMENDED, BEST_OBSERVED}
    table = every[every.point == RECOMMENDED]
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


def test_confirm_csv_intervals_are_the_predictions_of_the_analysis(confirmed):
    """Per confirmed point: the one-agent PI and the interval for a mean of 2 agents are those of
    analysis/prediction.csv, inside 0-100 %, and the verdict printed follows them."""
    folder, out = confirmed
    predictions = read_predictions(folder / "analysis" / "prediction.csv")
    table = pd.read_csv(folder / "confirm.csv")
    for point, rows in table.groupby("point"):
        p = predictions[point]
        agent, mean = rows[rows.row == "agent"].iloc[0], rows[rows.row == "mean"].iloc[0]
        if p.constant:
            assert np.isnan(mean.low) and "cannot be judged" in out
            continue
        assert (agent.low, agent.high) == pytest.approx(p.pi)
        assert (mean.low, mean.high) == pytest.approx(p.mean_interval(2))
        assert 0 <= mean.low <= agent.high <= 100 and mean.predicted == pytest.approx(p.fit)
        assert mean.high - mean.low <= agent.high - agent.low  # a mean of 2 is known better
        assert bool(mean.inside) == (mean.low <= mean.success_rate <= mean.high)
        assert ("The confirmation holds" if mean.inside else "does NOT hold") in out
    assert "Wrote " in out and "confirm.csv" in out


def test_prediction_and_its_intervals_match_statsmodels_glm_on_hand_made_results(tmp_path):
    """On results whose agents differ: the recommendation maximizes the final model; its
    prediction, CI, one-agent PI and interval for a mean of 2 agents against the quasi-binomial
    GLM fitted here with statsmodels (dispersion Pearson chi2 / df, t on its df)."""
    import statsmodels.api as sm

    folder, agents = handmade_study(tmp_path)
    code, out = run("analyze", folder)
    assert code == 0, out
    predictions = read_predictions(folder / "analysis" / "prediction.csv")
    prediction = predictions[RECOMMENDED]
    recommended = pd.read_csv(folder / "analysis" / "recommended.csv").set_index("factor")
    y, factors = agents.y.to_numpy(float), ["a2", "a3", "a5"]
    full = sm.OLS(y, sm.add_constant(agents[factors].to_numpy(float))).fit()
    active = [bool(full.pvalues[j] < 0.05) for j in (1, 2, 3)]
    assert active == [True, True, False] == list(recommended.active[factors])
    assert prediction.terms == "a2 + a3" and "binomial GLM" in prediction.method
    X = sm.add_constant(agents[["a2", "a3"]].to_numpy(float))
    ols = sm.OLS(y, X).fit()
    best = [float(np.sign(ols.params[1])), float(np.sign(ols.params[2]))]
    assert list(recommended.coded[factors]) == [*best, 0.0]
    successes = 2 * y  # two repeats of 100 episodes per agent
    endog = np.column_stack([successes, 200 - successes])
    plain = sm.GLM(endog, X, family=sm.families.Binomial()).fit()
    phi = plain.pearson_chi2 / plain.df_resid
    assert phi > 1  # seed-to-seed spread overdisperses the counts
    glm = sm.GLM(endog, X, family=sm.families.Binomial()).fit(scale=phi, use_t=True)
    frame = glm.get_prediction(np.array([[1.0, *best]])).summary_frame(alpha=0.05).iloc[0]
    assert prediction.fit == pytest.approx(100 * frame["mean"])
    assert prediction.ci == pytest.approx((100 * frame.mean_ci_lower, 100 * frame.mean_ci_upper))
    eta, mu = math.log(frame["mean"] / (1 - frame["mean"])), frame["mean"]
    se_eta = frame.mean_se / (mu * (1 - mu))
    assert (prediction.fit_scale, prediction.se_fit_scale) == pytest.approx((eta, se_eta))
    assert prediction.unit_var_scale == pytest.approx(phi / (200 * mu * (1 - mu)))
    assert prediction.new_unit == "beta"
    for n in (1, 2):  # new agents: the beta mixture of the GLM's moments, simulated
        assert prediction.mean_interval(n) == pytest.approx(
            simulated_interval(eta, se_eta, phi / 200, glm.df_resid, n), abs=1.0)
    low, high = prediction.mean_interval(2)
    assert judge([high - 0.01] * 2, prediction).holds is True
    assert judge([high + 0.01] * 2, prediction).holds is False
    # the best observed design point: the highest agents' mean, predicted by the same model
    observed = recommended.best_observed_coded[factors].to_numpy()
    means = agents.groupby(factors).y.mean()
    assert means.loc[tuple(observed)] == means.max() == recommended.best_observed_mean.iloc[0]
    at = glm.get_prediction(np.array([[1.0, *observed[:2]]])).summary_frame().iloc[0]
    assert predictions[BEST_OBSERVED].fit == pytest.approx(100 * at["mean"])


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
    assert len(seeds) == 2 and not seeds & {job.seed for job in study_jobs(spec)}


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
    keep = ["point", "row", "agent", "seed", "repeat", "success_rate"]
    pd.testing.assert_frame_equal(table[table.agent <= 2][keep].reset_index(drop=True),
                                  old[old.agent <= 2][keep].reset_index(drop=True))
    for k in (1, 2, 3):
        log = (copy / "confirm" / f"agent-{k}" / "job.log").read_text()
        assert log.count("starting afresh") == 1 and log.count("done in") == 1


def test_agents_trained_in_this_process_equal_those_of_the_pool(study, confirmed, tmp_path):
    from doe.run.confirm import confirm
    from doe.run.folder import StudyFolder

    pooled, _ = confirmed  # `doe confirm`: one pack per point on a pool of all cores
    copy = tmp_path / "tiny"
    shutil.copytree(study, copy)
    spec, folder = StudyFolder.open(copy)
    result = confirm(spec, folder, agents=2)  # no pool: every agent in this process
    assert not result.failed and {v.point for v in result.verdicts} == {RECOMMENDED,
                                                                        BEST_OBSERVED}
    keep = ["point", "row", "agent", "seed", "repeat", "success_rate", "inside"]
    pd.testing.assert_frame_equal(pd.read_csv(copy / "confirm.csv")[keep],
                                  pd.read_csv(pooled / "confirm.csv")[keep])


def test_report_shows_the_confirmation_and_the_first_agents_trajectories(confirmed, tmp_path):
    folder, _ = confirmed
    copy = tmp_path / "tiny"
    shutil.copytree(folder, copy)
    code, out = run("report", copy)
    assert code == 0, out
    md = (copy / "report" / "report.md").read_text()
    table = pd.read_csv(copy / "confirm.csv")
    shown = pd.read_csv(copy / "report" / "tables" / "confirm.csv")
    assert list(shown.row) == ["agent", "agent", "mean"] * table.point.nunique()
    assert list(shown.success_rate) == list(table[table.row != "repeat"].success_rate)
    mean = table[table.row == "mean"].iloc[0]
    assert "## 6. Confirmation" in md and f"{mean.success_rate:.4g}%" in md
    assert f"[{mean.low:.4g}, {mean.high:.4g}]" in md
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
