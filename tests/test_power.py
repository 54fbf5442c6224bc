"""Power of a planned design: the noncentral t by hand, a Monte-Carlo simulation of the design,
and what `doe plan` prints."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from doe_cli import TINY, handmade_study, run
from scipy import stats

from doe.design.factorial import full_factorial
from doe.design.spec import StudySpec
from doe.stats.power import (
    design_df,
    design_power,
    detectable_effect,
    effect_power,
    surface_power,
)


def test_power_by_hand_from_the_noncentral_t():
    # 2^3 in 2 replicates, full model: 16 units, 8 params, 8 error df; sigma 10, effect 20
    # se(effect) = 2 * 10 / 4 = 5, noncentrality 4, critical t(0.975, 8) = 2.306
    crit = stats.t.ppf(0.975, 8)
    hand = stats.nct.sf(crit, 8, 4.0) + stats.nct.cdf(-crit, 8, 4.0)
    assert effect_power(20, 10, 16, 8, 0.05) == pytest.approx(hand)
    assert 0.85 < hand < 0.95
    effect = detectable_effect(10, 16, 8, 0.05)
    assert effect_power(effect, 10, 16, 8, 0.05) == pytest.approx(0.8)
    # the normal approximation (z_0.975 + z_0.8) se, which the t on 8 df exceeds
    assert effect > (1.96 + 0.8416) * 5


def test_power_matches_a_simulation_of_the_design():
    """Simulate y = effect/2 * A + N(0, sigma^2) on a 2^3 in 2 replicates; fit the full model by
    least squares; count |t| > t_crit for A."""
    rng = np.random.default_rng(11)
    x = np.tile(full_factorial("ABC").matrix, (2, 1))
    cols = [np.ones(16), *x.T, x[:, 0] * x[:, 1], x[:, 0] * x[:, 2], x[:, 1] * x[:, 2], x.prod(1)]
    X = np.column_stack(cols)
    sigma, effect, sims = 10.0, 15.0, 4000
    y = effect / 2 * x[:, 0] + rng.normal(0, sigma, (sims, 16))
    coef = y @ X / 16  # orthogonal +-1 columns
    resid = y - coef @ X.T
    se = np.sqrt((resid**2).sum(1) / 8 / 16)
    hits = np.abs(coef[:, 1] / se) > stats.t.ppf(0.975, 8)
    power = effect_power(effect, sigma, 16, 8, 0.05)
    assert hits.mean() == pytest.approx(power, abs=4 * math.sqrt(power * (1 - power) / sims))


def test_design_df_and_the_replicates_for_a_target(tmp_path):
    (tmp_path / "t.yaml").write_text(yaml.safe_dump(
        {**TINY, "design": {"type": "full"}}, sort_keys=False))
    spec = StudySpec.load(tmp_path / "t.yaml")
    assert design_df(spec, 1, 3) == (8, 0) and design_df(spec, 2, 3) == (16, 8)
    assert design_df(spec, 1, 2) == (8, 1)
    p = design_power(spec, 10.0, target=20.0)
    assert (p.df, p.order, p.factorial_units) == (1, 2, 8)  # 3-factor term pooled
    assert p.replicates_for_target == 2  # 16 units on 8 df: the power of the test above
    assert effect_power(20, 10, 8, 1, 0.05) < 0.8


def test_plan_prints_power_from_sigma_or_an_analysed_study(tmp_path):
    folder, _ = handmade_study(tmp_path)
    assert run("analyze", folder)[0] == 0
    code, out = run("plan", tmp_path / "tiny.yaml", "--out", tmp_path / "p", "--sigma", "5",
                    "--target-effect", "10")
    assert code == 0, out
    spec = StudySpec.load(tmp_path / "tiny.yaml")
    p = design_power(spec, 5.0, 10.0)
    assert f"the smallest effect detected with 80% power is {p.effect:.4g}" in out
    assert f"an effect of 10 needs {p.replicates_for_target} replicate(s)" in out
    code, out = run("plan", tmp_path / "tiny.yaml", "--out", tmp_path / "q", "--sigma-from",
                    folder)
    assert code == 0 and "seed-to-seed" in out and "variance.csv" in out
    code, out = run("plan", tmp_path / "tiny.yaml", "--out", tmp_path / "r", "--sigma-from",
                    tmp_path / "nothing")
    assert code == 2 and "--sigma-from" in out and not (tmp_path / "r").exists()


# -- second-order models: the term classes of a response-surface design ------------------------

def ccd_spec(tmp_path, design: dict, **extra) -> StudySpec:
    """A study of TINY's first ``k`` factors with ``design``."""
    k = extra.pop("k", 2)
    factors = dict(list(TINY["factors"].items())[:k])
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(
        {**TINY, "factors": factors, "design": design, **extra}, sort_keys=False))
    return StudySpec.load(tmp_path / "s.yaml")


def test_surface_power_of_a_rotatable_ccd_by_hand(tmp_path):
    """k = 2, alpha = sqrt 2, 5 center runs: N = 13, 6 parameters, 7 residual df. By formula
    (Myers, Montgomery and Anderson-Cook 7.2): x_i'x_i = F + 2 alpha^2 = 8, so c_lin = 1/8;
    (x1 x2)'(x1 x2) = F = 4, so c_int = 1/4; the block [1, x1^2, x2^2] of X'X is
    [[N, s, s], [s, a, b], [s, b, a]] with s = 8, a = F + 2 alpha^4 = 12, b = F = 4, whose
    inverse's square diagonal is (1/p)(1 - q/(p + 2q)), p = a - b = 8, q = b - s^2/N: 0.14375."""
    spec = ccd_spec(tmp_path, {"type": "ccd", "center_points": 5})
    p = surface_power(spec, 5.0)
    assert (p.runs, p.parameters, p.df) == (13, 6, 7)
    q = 4 - 64 / 13
    c = {"Linear": 1 / 8, "2-Way Interaction": 1 / 4, "Square": (1 - q / (8 + 2 * q)) / 8}
    assert c["Square"] == pytest.approx(0.14375)
    crit = stats.t.ppf(0.975, 7)
    span = {"Linear": 2 * math.sqrt(2), "2-Way Interaction": 2.0, "Square": 2.0}  # r = sqrt 2
    for cls in p.classes:
        nc = cls.coefficient / (5.0 * math.sqrt(c[cls.group]))
        assert stats.nct.sf(crit, 7, nc) + stats.nct.cdf(-crit, 7, nc) == pytest.approx(0.8)
        assert cls.change == pytest.approx(cls.coefficient * span[cls.group])
        assert (cls.terms, cls.missing) == ({"2-Way Interaction": 1}.get(cls.group, 2), 0)


def test_surface_power_matches_a_simulation_of_the_design(tmp_path):
    """Simulate y = true second-order model + N(0, sigma^2) on the planned CCD, with each class's
    smallest detectable coefficient on one of its terms; fit the model with statsmodels OLS;
    count p < alpha. 1000 reps: the binomial standard error of a rejection rate of 0.8 is
    0.0126, the tolerance four of them."""
    import statsmodels.api as sm

    spec = ccd_spec(tmp_path, {"type": "ccd", "center_points": 3, "alpha": "face"}, k=3)
    sigma = 4.0
    p = surface_power(spec, sigma)
    b = {cls.group: cls.coefficient for cls in p.classes}
    x = spec.runs[[f"{n}_coded" for n in spec.factor_names]].to_numpy(float)
    X = np.column_stack([np.ones(len(x)), x, x**2, x[:, 0] * x[:, 1], x[:, 0] * x[:, 2],
                         x[:, 1] * x[:, 2]])
    assert len(x) - X.shape[1] == p.df == 7
    mean = 50 + b["Linear"] * x[:, 0] + b["Square"] * x[:, 1] ** 2 + b["2-Way Interaction"] * (
        x[:, 0] * x[:, 2])
    rng = np.random.default_rng(5)
    reps = 1000
    hits = np.zeros(3)
    columns = [1, 5, 8]  # x1, x2^2, x1:x3 (every term of a face-centred CCD's class is alike)
    for _ in range(reps):
        fit = sm.OLS(mean + rng.normal(0, sigma, len(x)), X).fit()
        hits += fit.pvalues[columns] < 0.05
    assert hits / reps == pytest.approx([0.8] * 3, abs=4 * math.sqrt(0.16 / reps))


def test_plan_prints_the_term_class_power_of_a_surface_design(tmp_path):
    (tmp_path / "ccd.yaml").write_text(yaml.safe_dump(
        {**TINY, "design": {"type": "ccd", "center_points": 3}}, sort_keys=False))
    code, out = run("plan", tmp_path / "ccd.yaml", "--out", tmp_path / "ccd", "--sigma", "5")
    assert code == 0, out
    p = surface_power(StudySpec.load(tmp_path / "ccd.yaml"), 5.0)
    assert "Power of the second-order model" in out and f"{p.df} residual df" in out
    flat = " ".join(out.split())
    for cls in p.classes:
        assert f"{cls.group} │ {cls.terms} │ {cls.coefficient:.4g} │ {cls.change:.4g}" in flat
    # a 2^(3-1) with one added center run: as many parameters as runs, nothing to test with
    (tmp_path / "sat.yaml").write_text(yaml.safe_dump(
        {**TINY, "augment": [{"with": "center", "center_points": 1}]}, sort_keys=False))
    code, out = run("plan", tmp_path / "sat.yaml", "--out", tmp_path / "sat", "--sigma", "5")
    assert code == 0, out
    assert "0 residual df" in out and "no residual degrees of freedom" in out
