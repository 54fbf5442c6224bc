"""The recommendation and its prediction: the goal's corner, the best observed point, intervals
that stay inside 0-100 % for rates (against statsmodels' GLM), constant and aliased factors."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest
import statsmodels.api as sm

from doe.design.spec import AnalysisSpec
from doe.stats.analysis import analyze
from doe.stats.dataset import from_table
from doe.stats.prediction import BEST_OBSERVED, RECOMMENDED


def rates_table(rate, replicates: int = 2, episodes: int = 100, seed: int = 0) -> pd.DataFrame:
    """A replicated 2^3 factorial of success counts; ``rate(A, B, C)`` in % plus seeded noise."""
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(replicates):
        for c, b, a in itertools.product((-1, 1), repeat=3):
            p = np.clip(rate(a, b, c) + rng.normal(0, 3), 0, 100) / 100
            s = int(rng.binomial(episodes, p))
            rows.append({"A": a, "B": b, "C": c, "episodes": episodes, "successes": s,
                         "success_rate": 100 * s / episodes})
    return pd.DataFrame(rows)


def analysis_of(table: pd.DataFrame, factors=("A", "B", "C"), **options):
    return analyze(from_table(table, "t.csv", list(factors)), AnalysisSpec(**options))


def known(a, b, c):
    return 50 + 15 * a - 10 * b + 5 * a * b  # best (+, -): 70; worst (-, +): 20


def test_goal_minimize_picks_the_opposite_corner_and_the_worst_observed_point():
    table = rates_table(known)
    high = analysis_of(table).recommended.set_index("factor")
    low = analysis_of(table, goal="minimize").recommended.set_index("factor")
    assert list(high.coded[["A", "B"]]) == [1, -1] and list(low.coded[["A", "B"]]) == [-1, 1]
    assert high.coded["C"] == low.coded["C"] == 0 and not high.active["C"]
    means = table.groupby(["A", "B", "C"]).success_rate.mean()
    assert tuple(high.best_observed_coded) == means.idxmax()
    assert tuple(low.best_observed_coded) == means.idxmin()
    assert high.best_observed_mean.iloc[0] == pytest.approx(means.max())


def test_rate_intervals_stay_inside_0_100_and_are_the_quasi_binomial_glm():
    """Rates near 0 %: the OLS PI of the same model runs below 0; the GLM's does not."""
    table = rates_table(lambda a, b, c: 6 + 4 * a, seed=2)
    a = analysis_of(table, goal="minimize")
    p = a.predictions[0]
    assert p.point == RECOMMENDED and "binomial GLM" in p.method and p.terms == "A"
    X = sm.add_constant(table[["A"]].to_numpy(float))
    endog = table[["successes"]].assign(f=table.episodes - table.successes).to_numpy()
    plain = sm.GLM(endog, X, family=sm.families.Binomial()).fit()
    phi = max(1.0, plain.pearson_chi2 / plain.df_resid)
    glm = sm.GLM(endog, X, family=sm.families.Binomial()).fit(scale=phi, use_t=True)
    ci = glm.get_prediction(np.array([[1.0, -1.0]])).conf_int(alpha=0.05)[0]
    assert p.ci == pytest.approx(tuple(100 * ci))
    assert 0 < p.pi[0] < p.ci[0] < p.fit < p.ci[1] < p.pi[1] < 100
    ols = a.final.intervals(np.array([-1.0, 0, 0]))[1]
    assert ols[0] < 0  # what an untransformed interval would have said


def test_a_glm_that_separates_is_fitted_by_firth_and_stays_bounded():
    table = rates_table(lambda a, b, c: 0 if a < 0 else 60, seed=1)
    table.loc[table.A < 0, ["successes", "success_rate"]] = 0
    a = analysis_of(table, goal="minimize")
    p = a.predictions[0]
    assert p.terms == "A" and "Firth's penalised likelihood" in p.method
    # the final model (A alone) is saturated in A's two cells: Firth's fitted rate of a cell is
    # its successes + 1/2 over its episodes + 1
    low = table[table.A < 0]
    assert p.fit == pytest.approx(100 * 0.5 / (low.episodes.sum() + 1), rel=1e-6)
    assert p.link == "logit" and 0 < p.ci[0] < p.fit < p.ci[1] < 100
    assert 0 <= p.pi[0] <= p.pi[1] < 100  # a new agent may well fail every episode there
    assert any("Firth's penalised likelihood" in note for note in a.notes)


def test_a_constant_response_predicts_nothing():
    table = rates_table(lambda a, b, c: 0)
    table[["successes", "success_rate"]] = 0
    a = analysis_of(table)
    assert all(p.constant for p in a.predictions)
    assert np.isnan(a.predictions[0].pi).all()
    assert {p.point for p in a.predictions} == {RECOMMENDED, BEST_OBSERVED}


def test_a_fully_aliased_factor_is_named_not_called_inactive():
    table = rates_table(known).assign(D=lambda t: -t.A)
    a = analysis_of(table, factors=("A", "B", "C", "D"))
    rec = a.recommended.set_index("factor")
    assert rec.aliased_with["D"] == "A" and rec.aliased_with["A"] == ""
    assert rec.coded["A"] == 1 and rec.coded["D"] == -1  # D = -A moves with A
    assert any("D" in n and "aliased" in n and "A" in n for n in a.notes)


def test_doe_analyze_goal_flag(tmp_path):
    from doe_cli import run

    csv = tmp_path / "t.csv"
    rates_table(known).to_csv(csv, index=False)
    code, out = run("analyze", csv, "--factors", "A,B,C", "--goal", "minimize")
    assert code == 0, out
    rec = pd.read_csv(tmp_path / "analysis" / "recommended.csv").set_index("factor")
    assert list(rec.coded[["A", "B"]]) == [-1, 1] and "minimize the fitted model" in out
    prediction = pd.read_csv(tmp_path / "analysis" / "prediction.csv")
    assert list(prediction.point) == [RECOMMENDED, BEST_OBSERVED]
    assert prediction.method.str.contains("binomial GLM").all()
    assert (prediction[["ci_low", "pi_low"]] > 0).all(axis=None)
    assert (prediction[["ci_high", "pi_high"]] < 100).all(axis=None)


def test_the_share_of_agents_that_learned_is_a_binomial_response():
    # 2^2, three agents per point: every agent learns at A = +1, one in three at (-1, -1), none
    # at (-1, +1). Each agent is one trial, so the point is a binomial count of 3; the model
    # with A, B and A:B is saturated in the four points: Firth's fitted share of a point is
    # (learned + 1/2) / (3 + 1)
    learned = {(-1, -1): [1, 0, 0], (1, -1): [1, 1, 1], (-1, 1): [0, 0, 0], (1, 1): [1, 1, 1]}
    rows = [{"std_order": k, "seed": 10 * k + i, "A": a, "B": b, "learned_successes": y,
             "learned_episodes": 1, "learned_success_rate": 100.0 * y}
            for k, ((a, b), ys) in enumerate(learned.items(), start=1) for i, y in enumerate(ys)]
    a = analyze(from_table(pd.DataFrame(rows), "t.csv", ["A", "B"], "learned_success_rate"),
                AnalysisSpec(goal="minimize", alpha=0.5))
    assert a.glm is not None and a.glm_summary["method"] == "Firth's penalised likelihood"
    p = a.predictions[0]
    assert p.terms == "A + B + A:B" and "Firth" in p.method
    assert p.fit == pytest.approx(100 * 0.5 / 4, rel=1e-6)  # (-1, +1): none of 3 learned
    assert 0 < p.ci[0] < p.fit < p.ci[1] < 100
