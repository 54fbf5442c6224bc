"""The analysis against published worked examples, brute-force references and statsmodels.

Published values (typed in, see tests/data/README.md for the sources):
- Montgomery, Design and Analysis of Experiments, 8th ed.: Example 6.1 (Table 6.5), Example 6.2
  (Tables 6.11-6.12 and the reduced model A, C, D, AC, AD with R-sq 0.9660, adj 0.9489,
  pred 0.9128), Example 6.6 (center points, Table 6.22), Example 8.1 (Table 8.4) and
  Example 8.2 (Tables 8.6, 8.7).
- Box, Hunter & Hunter, Statistics for Experimenters, 2nd ed., pilot-plant 2^3 (Table 5.3).
- Lenth (1989), Technometrics 31(4): PSE, ME and SME, computed here by hand.
"""

import itertools
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import statsmodels.api as sm
import statsmodels.formula.api as smf
from statsmodels.stats.anova import anova_lm

from doe.design.factorial import full_factorial
from doe.design.spec import StudySpec
from doe.run.jobs import study_jobs
from doe.stats.analysis import Options, analyze, lenth
from doe.stats.dataset import from_results, from_table, load_dataset
from doe.stats.model import Fit, Frame, candidate_terms
from navdoe.errors import InputError

DATA = Path(__file__).parent / "data"
STUDIES = Path(__file__).resolve().parents[1] / "studies"


def load(name, factors, **kw):
    return load_dataset(DATA / name, None, factors, **kw)


def by_term(table, column):
    return table.set_index("term" if "term" in table else "source")[column]


# -- Montgomery Example 6.2: unreplicated 2^4 ------------------------------------------------

FILTRATION_EFFECTS = {  # Montgomery Table 6.12
    "A": 21.625, "B": 3.125, "C": 9.875, "D": 14.625, "A:B": 0.125, "A:C": -18.125,
    "A:D": 16.625, "B:C": 2.375, "B:D": -0.375, "C:D": -1.125, "A:B:C": 1.875, "A:B:D": 4.125,
    "A:C:D": -1.625, "B:C:D": -2.625, "A:B:C:D": 1.375}
FILTRATION_SS = {  # Montgomery Table 6.12, sum of squares (to two decimals)
    "A": 1870.56, "B": 39.06, "C": 390.06, "D": 855.56, "A:B": 0.06, "A:C": 1314.06,
    "A:D": 1105.56, "B:C": 22.56, "B:D": 0.56, "C:D": 5.06, "A:B:C": 14.06, "A:B:D": 68.06,
    "A:C:D": 10.56, "B:C:D": 27.56, "A:B:C:D": 7.56}


def test_filtration_effects_and_sums_of_squares():
    a = analyze(load("montgomery_6_2_filtration.csv", list("ABCD"), response="rate"), Options())
    effects = by_term(a.effects, "effect")
    for term, value in FILTRATION_EFFECTS.items():
        assert effects[term] == pytest.approx(value, abs=1e-9)
    assert by_term(a.effects, "coef")["Constant"] == pytest.approx(70.0625)
    ss = by_term(a.anova(), "adj_ss")
    for term, value in FILTRATION_SS.items():
        assert ss[term] == pytest.approx(value, abs=0.005)
    assert ss["Total"] == pytest.approx(5730.94, abs=0.005)
    assert a.fit.df_resid == 0 and a.anova().set_index("source").loc["Error", "df"] == 0


def test_lenth_on_the_filtration_effects_by_hand():
    # |effects| sorted: .125 .375 1.125 1.375 1.625 1.875 2.375 2.625 3.125 4.125 9.875 14.625
    # 16.625 18.125 21.625; median 2.625 -> s0 = 3.9375, 2.5 s0 = 9.84375; the ten below it have
    # median (1.625 + 1.875) / 2 = 1.75 -> PSE = 2.625. d = 15/3 = 5: t(.975, 5) = 2.571,
    # gamma = (1 + .95^(1/15)) / 2 = .99829, t(gamma, 5) = 5.22 (Lenth 1989, Table 1 for m = 15).
    result = lenth(np.array(list(FILTRATION_EFFECTS.values())), 0.05)
    assert result.pse == pytest.approx(2.625)
    assert result.me == pytest.approx(2.571 * 2.625, rel=2e-4)
    assert result.sme == pytest.approx(5.22 * 2.625, rel=2e-3)
    a = analyze(load("montgomery_6_2_filtration.csv", list("ABCD"), response="rate"), Options())
    assert a.lenth.pse == pytest.approx(2.625)
    assert sorted(a.active_terms()) == ["A", "A:C", "A:D", "C", "D"]  # Montgomery's model
    assert a.active_terms()[0] == "A"


def test_filtration_reduced_model_matches_montgomery():
    a = analyze(load("montgomery_6_2_filtration.csv", list("ABCD"), response="rate"),
                Options(reduce=True))
    assert [t for t in a.term_effects().term] == ["A", "C", "D", "A:C", "A:D"]
    anova = a.anova().set_index("source")
    assert anova.loc["Error", "df"] == 10 and anova.loc["Error", "adj_ss"] == pytest.approx(195.125)
    # projection into a replicated 2^3 in A, C, D: pure error 179.50 on 8 df (Montgomery Table 6.13)
    assert anova.loc["Pure Error", "adj_ss"] == pytest.approx(179.5)
    assert anova.loc["Lack-of-Fit", "df"] == 2
    s = a.model_summary()
    assert s["r_sq"] == pytest.approx(0.9660, abs=5e-5)
    assert s["r_sq_adj"] == pytest.approx(0.9489, abs=5e-5)
    assert s["r_sq_pred"] == pytest.approx(0.9128, abs=5e-5)
    assert s["s"] == pytest.approx(4.42, abs=5e-3)
    # best corner: A high, C low, D high (Montgomery's conclusion), B at mid-range
    rec = a.recommended.set_index("factor")
    assert list(rec.coded) == [1, 0, -1, 1] and list(rec.active) == [True, False, True, True]
    p = a.prediction.iloc[0]
    assert p.fit == pytest.approx(70.0625 + 10.8125 - 4.9375 + 7.3125 + 9.0625 + 8.3125)
    assert p.ci_low < p.fit < p.ci_high and p.pi_low < p.ci_low and p.df == 10


# -- Montgomery Example 6.1: replicated 2^3 -------------------------------------------------

def test_plasma_etch_anova_with_replicates():
    data = load("montgomery_6_1_plasma_etch.csv", ["gap", "flow", "power"],
                replicates=["rep1", "rep2"])
    assert data.n == 16 and data.levels[0] == (0.8, 1.2)
    a = analyze(data, Options())
    effects = by_term(a.effects, "effect")
    expected = {"gap": -101.625, "flow": 7.375, "gap:flow": -24.875, "power": 306.125,
                "gap:power": -153.625, "flow:power": -2.125, "gap:flow:power": 5.625}
    for term, value in expected.items():
        assert effects[term] == pytest.approx(value)
    anova = a.anova().set_index("source")
    table_6_5 = {"gap": (41310.5625, 18.34), "flow": (217.5625, 0.10),
                 "power": (374850.0625, 166.41),
                 "gap:flow": (2475.0625, 1.10), "gap:power": (94402.5625, 41.91),
                 "flow:power": (18.0625, 0.01), "gap:flow:power": (126.5625, 0.06)}
    for term, (ss, f) in table_6_5.items():
        assert anova.loc[term, "adj_ss"] == pytest.approx(ss)
        assert anova.loc[term, "f_value"] == pytest.approx(f, abs=0.005)
    assert anova.loc["Error", "adj_ss"] == pytest.approx(18020.5) and anova.loc["Error", "df"] == 8
    assert anova.loc["Total", "adj_ss"] == pytest.approx(531420.9375)
    assert a.model_summary()["r_sq"] == pytest.approx(0.9661, abs=5e-5)
    reduced = analyze(data, Options(reduce=True))
    assert list(reduced.term_effects().term) == ["gap", "power", "gap:power"]
    assert reduced.model_summary()["r_sq"] == pytest.approx(0.9608, abs=5e-5)
    rec = reduced.recommended.set_index("factor")
    assert (rec.loc["gap", "value"], rec.loc["power", "value"], rec.loc["flow", "value"]) == \
        (0.8, 325, 162.5)


# -- fractions: Montgomery Examples 8.1 and 8.2 -------------------------------------------------

def test_half_fraction_of_the_filtration_data_example_8_1():
    table = pd.read_csv(DATA / "montgomery_6_2_filtration.csv")
    half = table[table[list("ABCD")].prod(axis=1) == 1].reset_index(drop=True)
    a = analyze(from_table(half, "half", list("ABCD"), "rate"), Options())
    # Montgomery Table 8.4: A + BCD, B + ACD, C + ABD, D + ABC, AB + CD, AC + BD, AD + BC
    expected = {"A": 19.0, "B": 1.5, "C": 14.0, "D": 16.5, "A:B": -1.0, "A:C": -18.5, "A:D": 19.0}
    assert by_term(a.term_effects(), "effect").to_dict() == pytest.approx(expected)
    assert a.aliased["C:D"] == "A:B" and a.aliased["B:C:D"] == "A" and a.aliased["A:B:C:D"] is None


def test_ic_yield_fraction_example_8_2():
    data = load("montgomery_8_2_ic_yield.csv", list("ABCDE"), response="yield")
    a = analyze(data, Options(max_order=2))
    table_8_6 = {"A": 11.125, "B": 33.875, "C": 10.875, "D": -0.875, "E": 0.625, "A:B": 6.875,
                 "A:C": 0.375, "A:D": 1.125, "A:E": 1.125, "B:C": 0.625, "B:D": -0.125,
                 "B:E": -0.125, "C:D": 0.875, "C:E": 0.375, "D:E": -1.375}
    assert by_term(a.term_effects(), "effect").to_dict() == pytest.approx(table_8_6)
    reduced = analyze(data, Options(max_order=2, reduce=True))
    anova = reduced.anova().set_index("source")
    table_8_7 = {"A": 495.0625, "B": 4590.0625, "C": 473.0625, "A:B": 189.0625}
    assert list(reduced.term_effects().term) == list(table_8_7)
    for term, ss in table_8_7.items():
        assert anova.loc[term, "adj_ss"] == pytest.approx(ss)
    assert anova.loc["Error", "adj_ss"] == pytest.approx(28.1875) and anova.loc["Error", "df"] == 11


# -- Montgomery Example 6.6: center points and curvature -----------------------------------

def test_center_points_give_curvature_and_pure_error():
    a = analyze(load("montgomery_6_6_center_points.csv", ["time", "temp"], response="yield"),
                Options())
    anova = a.anova().set_index("source")
    table_6_22 = {"time": (2.4025, 55.87), "temp": (0.4225, 9.83), "time:temp": (0.0025, 0.06),
                  "Curvature": (0.0027, 0.06)}
    for source, (ss, f) in table_6_22.items():
        assert anova.loc[source, "adj_ss"] == pytest.approx(ss, abs=5e-5)
        assert anova.loc[source, "f_value"] == pytest.approx(f, abs=0.005)
    assert anova.loc["Error", "adj_ss"] == pytest.approx(0.1720) and anova.loc["Error", "df"] == 4
    assert anova.loc["Total", "adj_ss"] == pytest.approx(3.0022, abs=5e-5)
    effects = by_term(a.effects, "effect")
    assert [effects["time"], effects["temp"], effects["time:temp"]] == \
        pytest.approx([1.55, 0.65, -0.05])
    # Ct Pt coefficient = center mean - factorial mean = 40.46 - 40.425
    assert by_term(a.effects, "coef")["Ct Pt"] == pytest.approx(0.035)


# -- BHH pilot plant ------------------------------------------------------------------------

def test_pilot_plant_effects_and_lenth_by_hand():
    a = analyze(load("bhh_pilot_plant.csv", list("TCK"), response="y"), Options())
    expected = {"T": 23.0, "C": -5.0, "K": 1.5, "T:C": 1.5, "T:K": 10.0, "C:K": 0.0, "T:C:K": 0.5}
    assert by_term(a.term_effects(), "effect").to_dict() == pytest.approx(expected, abs=1e-9)
    # |c| = 0 .5 1.5 1.5 5 10 23: median 1.5, s0 = 2.25, below 5.625: 0 .5 1.5 1.5 5 -> PSE 2.25
    assert a.lenth.pse == pytest.approx(2.25)
    assert a.active_terms() == ["T", "T:K"]


# -- independent references: statsmodels, numpy, brute force --------------------------------

@pytest.fixture
def unbalanced():
    """A 2^3 with two replicates, three runs missing, random response."""
    rng = np.random.default_rng(11)
    X = np.tile(full_factorial("ABC").matrix, (2, 1))[3:]
    y = 10 + 3 * X[:, 0] - 2 * X[:, 1] * X[:, 2] + rng.normal(0, 1, len(X))
    return X, y


def test_fit_matches_statsmodels_ols_and_type_iii(unbalanced):
    X, y = unbalanced
    frame = Frame(X, ("A", "B", "C"))
    terms, dropped = frame.estimable(candidate_terms(3))
    assert len(terms) == 7 and not dropped
    fit = Fit(frame, terms, y)
    df = pd.DataFrame(X, columns=list("ABC")).assign(y=y)
    ref = smf.ols("y ~ A * B * C", df).fit()
    coef = fit.coefficients().set_index("term")
    names = {"Intercept": "Constant", "A:B": "A:B", "A:C": "A:C", "B:C": "B:C", "A:B:C": "A:B:C"}
    for ref_name in ref.params.index:
        ours = names.get(ref_name, ref_name)
        assert coef.loc[ours, "coef"] == pytest.approx(ref.params[ref_name])
        assert coef.loc[ours, "se_coef"] == pytest.approx(ref.bse[ref_name])
        assert coef.loc[ours, "p_value"] == pytest.approx(ref.pvalues[ref_name])
    type3 = anova_lm(ref, typ=3)
    anova = fit.anova().set_index("source")
    for term in ("A", "B", "C", "A:B", "A:C", "B:C", "A:B:C"):
        assert anova.loc[term, "adj_ss"] == pytest.approx(type3.loc[term, "sum_sq"])
        assert anova.loc[term, "p_value"] == pytest.approx(type3.loc[term, "PR(>F)"])
    assert anova.loc["Model", "f_value"] == pytest.approx(ref.fvalue)
    s = fit.summary()
    assert (s["r_sq"], s["r_sq_adj"]) == pytest.approx((ref.rsquared, ref.rsquared_adj))
    lstsq = np.linalg.lstsq(sm.add_constant(np.column_stack(
        [X[:, list(t)].prod(axis=1) for t in terms])), y, rcond=None)[0]
    assert fit.coef == pytest.approx(lstsq)


def test_predicted_r_squared_is_leave_one_out(unbalanced):
    X, y = unbalanced
    frame = Frame(X, ("A", "B", "C"))
    terms = [(0,), (1,), (2,), (1, 2)]
    fit = Fit(frame, terms, y)
    press = 0.0
    for i in range(len(y)):  # brute force: refit without unit i, predict it
        keep = np.arange(len(y)) != i
        sub = Fit(Frame(X[keep], ("A", "B", "C")), terms, y[keep])
        press += (y[i] - sub.predict(X[i])[0]) ** 2
    assert fit.summary()["r_sq_pred"] == pytest.approx(1 - press / np.sum((y - y.mean()) ** 2))


def test_binomial_glm_by_hand_coefficients_dispersion_and_standard_errors():
    # 2^2 with two agents per cell: the GLM of A, B, A:B is saturated in the cells, so its fitted
    # probabilities are the pooled cell proportions and its coefficients the Hadamard transform
    # of their logits / 4; var(logit p_c) = 1 / (n_c p_c (1 - p_c)).
    s = np.array([30, 40, 60, 50, 45, 35, 90, 80])
    n = 100
    A = np.array([-1, -1, 1, 1, -1, -1, 1, 1])
    B = np.array([-1, -1, -1, -1, 1, 1, 1, 1])
    table = pd.DataFrame({"A": A, "B": B, "successes": s, "episodes": n, "success_rate": s})
    a = analyze(from_table(table, "t", ["A", "B"]), Options())
    cell = (A > 0) + 2 * (B > 0)
    p = np.array([s[cell == c].sum() / (2 * n) for c in range(4)])
    H = np.array([[1, -1, -1, 1], [1, 1, -1, -1], [1, -1, 1, -1], [1, 1, 1, 1]])  # 1, A, B, AB
    glm = a.glm.set_index("term")
    assert list(glm.coef) == pytest.approx(H.T @ np.log(p / (1 - p)) / 4)
    pearson = np.sum((s - n * p[cell]) ** 2 / (n * p[cell] * (1 - p[cell])))
    dispersion = pearson / (8 - 4)
    assert dispersion > 1 and a.glm_summary["dispersion"] == pytest.approx(dispersion)
    se = np.sqrt(dispersion) * np.sqrt(np.sum(1 / (2 * n * p * (1 - p)))) / 4
    assert glm.loc["A", "se_coef"] == pytest.approx(se, rel=1e-6)


def test_binomial_glm_of_an_unreplicated_design_uses_the_final_model():
    s = np.array([20, 61, 19, 58, 22, 60, 21, 62])
    table = pd.DataFrame({"A": [-1, 1] * 4, "B": [-1, -1, 1, 1] * 2, "C": [-1] * 4 + [1] * 4,
                          "successes": s, "episodes": 100, "success_rate": s})
    a = analyze(from_table(table, "t", ["A", "B", "C"]), Options())
    assert a.active_terms() == ["A"]
    assert list(a.glm.term) == ["Constant", "A"] and a.glm_summary["df_resid"] == 6


def test_logit_transform_uses_empirical_logits_and_back_transforms():
    s = np.array([0, 20, 50, 100, 10, 30, 60, 95])
    table = pd.DataFrame({"A": [-1, 1] * 4, "B": [-1, -1, 1, 1] * 2, "C": [-1] * 4 + [1] * 4,
                          "successes": s, "episodes": 100, "success_rate": s})
    a = analyze(from_table(table, "t", ["A", "B", "C"]), Options(transform="logit"))
    assert a.y == pytest.approx(np.log((s + 0.5) / (100 - s + 0.5)))
    assert a.label == "logit(success_rate)"
    p = a.prediction.iloc[0]
    assert p.fit == pytest.approx(100 / (1 + np.exp(-p.fit_scale)))
    arc = analyze(from_table(table, "t", ["A", "B", "C"]), Options(transform="arcsine"))
    assert arc.y == pytest.approx(np.arcsin(np.sqrt(s / 100)))


def test_reduction_keeps_hierarchy():
    rng = np.random.default_rng(3)
    X = np.tile(full_factorial("ABC").matrix, (3, 1))
    y = 5 + 4 * X[:, 0] + 3 * X[:, 0] * X[:, 1] + rng.normal(0, 0.3, len(X))
    a = analyze(from_table(pd.DataFrame(X, columns=list("ABC")).assign(y=y), "t", list("ABC"), "y"),
                Options(reduce=True))
    assert list(a.term_effects().term) == ["A", "B", "A:B"]  # B kept: it is inside A:B
    assert a.recommended.set_index("factor").loc["C", "active"] == np.False_


# -- round trip: design.csv -> synthetic results.csv -> analysis ----------------------------

def synthetic_results(spec, truth, mean=50.0, seed_sd=0.0, eval_sd=0.0, episodes=1000, rng=None):
    """results.csv rows for every job of ``spec``: success rate = mean + sum(effect/2 * term)."""
    rng = rng or np.random.default_rng(0)
    runs = spec.runs.set_index("std_order")
    repeats = spec.base_config.eval.repeats
    rows = []
    for job in study_jobs(spec):
        coded = {n: runs.loc[job.std_order, f"{n}_coded"] for n in spec.factor_names}
        agent = mean + rng.normal(0, seed_sd) if seed_sd else mean
        agent += sum(e / 2 * np.prod([coded[f] for f in t.split(":")]) for t, e in truth.items())
        for repeat in range(repeats):
            rate = np.clip(agent + (rng.normal(0, eval_sd) if eval_sd else 0), 0, 100)
            succ = int(round(rate / 100 * episodes))
            rows.append({"std_order": job.std_order, "run_order": job.run_order, **job.levels,
                         "seed": job.seed, "repeat": repeat, "episodes": episodes,
                         "successes": succ, "collisions": episodes - succ, "timeouts": 0,
                         "success_rate": 100 * succ / episodes})
    return pd.DataFrame(rows)


def test_round_trip_recovers_known_effects_of_the_half_fraction():
    spec = StudySpec.load(STUDIES / "paper-half.yaml")
    truth = {"a1": 20.0, "a3": -12.0, "a1:a4": 16.0}
    results = synthetic_results(spec, truth)
    a = analyze(from_results(results, "results.csv", spec), Options())
    effects = by_term(a.term_effects(), "effect")
    for term in effects.index:
        assert effects[term] == pytest.approx(truth.get(term, 0.0), abs=1e-9)
    assert a.lenth is not None and sorted(a.active_terms()) == sorted(truth)
    assert any("pseudo-replication" in n for n in a.notes)
    rec = a.recommended.set_index("factor")
    assert rec.loc["a1", "value"] == 0.5 and rec.loc["a3", "value"] == 0.01
    assert rec.loc["a4", "value"] == 2 and rec.loc["a2", "value"] == 10.5
    assert a.final.predict(rec.coded.to_numpy())[0] == pytest.approx(50 + 10 + 6 + 8)
    # the reported prediction is the binomial GLM's (logit scale), close to the additive truth
    assert a.predictions[0].fit == pytest.approx(74, abs=1)


def test_round_trip_with_seeds_blocks_and_center_points():
    spec = StudySpec.load(STUDIES / "robust.yaml")
    truth = {"a2": 10.0, "a5": -8.0, "a2:a5": 6.0}
    results = synthetic_results(spec, truth, seed_sd=2.0, eval_sd=1.0, rng=np.random.default_rng(4))
    data = from_results(results, "results.csv", spec)
    assert data.n == 54 and data.block is not None and int(data.center.sum()) == 6
    a = analyze(data, Options())
    assert not any("pseudo-replication" in n for n in a.notes)
    anova = a.anova().set_index("source")
    assert {"Blocks", "Curvature", "Error"} <= set(anova.index) and anova.loc["Blocks", "df"] == 2
    assert anova.loc["Error", "df"] == 54 - 1 - 2 - 15 - 1
    effects = by_term(a.term_effects(), "effect")
    se = by_term(a.term_effects(), "se_coef") * 2
    for term in effects.index:
        assert abs(effects[term] - truth.get(term, 0.0)) < 4 * se[term]
    assert set(truth) <= set(a.active_terms())
    variance = a.variance.set_index("component")
    assert variance.loc["evaluation repeat", "std_dev"] == pytest.approx(1.0, rel=0.25)
    assert variance.loc["training seed", "std_dev"] == pytest.approx(2.0, rel=0.35)
    assert a.glm is not None and a.glm_summary["dispersion"] > 1  # seeds overdisperse


def test_results_values_must_be_study_levels():
    spec = StudySpec.load(STUDIES / "paper-half.yaml")
    results = synthetic_results(spec, {"a1": 10.0})
    results.loc[0, "a2"] = 7.0
    with pytest.raises(InputError) as err:
        from_results(results, "results.csv", spec)
    assert (err.value.source, err.value.key) == ("results.csv", "a2")


def test_every_listed_term_is_estimable_in_the_full_factorial():
    frame = Frame(full_factorial("ABCDE").matrix, tuple("ABCDE"))
    terms, dropped = frame.estimable(candidate_terms(5))
    assert len(terms) == 31 and not dropped
    assert list(itertools.chain.from_iterable(terms[:5])) == [0, 1, 2, 3, 4]


def test_constant_response_is_analysed_with_a_note_not_a_crash(tmp_path):
    """Every agent at 0 % (common with tiny budgets): R-sq is undefined, nothing is active, every
    factor goes to mid-range, and the reader is told why."""
    rows = [{"A": a, "B": b, "C": a * b, "y": 0.0} for b in (-1, 1) for a in (-1, 1)]
    csv = tmp_path / "flat.csv"
    pd.DataFrame(rows).to_csv(csv, index=False)
    cmd = [sys.executable, "-m", "doe.cli", "analyze", str(csv), "--factors", "A,B,C",
           "--response", "y", "--out", str(tmp_path)]
    out = subprocess.run(cmd, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    summary = pd.read_csv(tmp_path / "analysis" / "model_summary.csv")
    assert summary[["r_sq", "r_sq_adj", "r_sq_pred"]].isna().all(axis=None)
    rec = pd.read_csv(tmp_path / "analysis" / "recommended.csv")
    assert not rec.active.any() and (rec.coded == 0).all()
    assert "constant" in (tmp_path / "analysis" / "notes.txt").read_text()
