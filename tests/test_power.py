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
from doe.stats.power import design_df, design_power, detectable_effect, effect_power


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
