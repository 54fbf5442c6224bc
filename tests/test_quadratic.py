"""The second-order analysis against published response-surface examples.

Montgomery, Design and Analysis of Experiments (8th ed.), Example 11.2 (Table 11.6): the
chemical process CCD in time and temperature, yield y1. Published: y = 79.94 + 0.995 x1 +
0.515 x2 - 1.376 x1^2 - 1.001 x2^2 + 0.250 x1x2; SS (Table 11.7) x1 7.92, x2 2.12, x1^2
13.18, x2^2 6.97, x1x2 0.25, residual 0.50 on 7 df, lack of fit 0.28 on 3, pure error 0.21 on
4; R-sq 0.9827; stationary point x1 = 0.389, x2 = 0.306 (86.95 min, 176.53 F), predicted yield
80.21; eigenvalues -0.9634 and -1.4147 (a maximum).

Myers and Montgomery, Response Surface Methodology (2nd ed.), Example 7.5: a Box-Behnken
design in temperature, agitation and rate, 15 runs, published ANOVA (partial SS) A 8.00,
B 55.12, C 45.13, A^2 200.83, B^2 12.98, C^2 48.52, AB 16.00, AC 484.00, BC 12.25, residual
51.25 on 5 df, lack of fit 33.25 on 3, pure error 18.00 on 2, total 933.73.
"""

import itertools

import numpy as np
import pandas as pd
import pytest

from doe.design.spec import AnalysisSpec
from doe.design.surface import supports_quadratic
from doe.stats.dataset import from_table
from doe.stats.quadratic import QuadraticFit, analyze_quadratic
from tests.doe_cli import run

CHEMICAL = pd.DataFrame({
    "time": [80, 80, 90, 90, 85, 85, 85, 85, 85, 92.07, 77.93, 85, 85],
    "temp": [170, 180, 170, 180, 175, 175, 175, 175, 175, 175, 175, 182.07, 167.93],
    "y": [76.5, 77.0, 78.0, 79.5, 79.9, 80.3, 80.0, 79.7, 79.8, 78.4, 75.6, 78.5, 77.0]})

RESIN = pd.DataFrame(
    [(-1, -1, 0, 53), (1, -1, 0, 58), (-1, 1, 0, 59), (1, 1, 0, 56), (-1, 0, -1, 64),
     (1, 0, -1, 45), (-1, 0, 1, 35), (1, 0, 1, 60), (0, -1, -1, 59), (0, 1, -1, 64),
     (0, -1, 1, 53), (0, 1, 1, 65), (0, 0, 0, 65), (0, 0, 0, 59), (0, 0, 0, 62)],
    columns=["A", "B", "C", "y"])


def analysis(table, factors, goal="maximize"):
    data = from_table(table, "t.csv", factors, "y", surface=True)
    return analyze_quadratic(data, AnalysisSpec(goal=goal))


def test_montgomery_example_11_2_coefficients_anova_and_stationary_point():
    a = analysis(CHEMICAL, ["time", "temp"])
    coef = a.fit.coefficients().set_index("term").coef
    published = {"Constant": 79.94, "time": 0.995, "temp": 0.515, "time^2": -1.376,
                 "temp^2": -1.001, "time:temp": 0.250}
    for term, value in published.items():
        assert coef[term] == pytest.approx(value, abs=6e-4), term
    ss = a.fit.anova().set_index("source")
    for source, value in {"time": 7.92, "temp": 2.12, "time^2": 13.18, "temp^2": 6.97,
                          "time:temp": 0.25, "Error": 0.50, "Lack-of-Fit": 0.28,
                          "Pure Error": 0.21}.items():
        assert ss.adj_ss[source] == pytest.approx(value, abs=6e-3), source
    assert (ss.df["Error"], ss.df["Lack-of-Fit"], ss.df["Pure Error"]) == (7, 3, 4)
    assert {"Linear", "Square", "2-Way Interaction"} <= set(ss.index)
    assert a.fit.summary()["r_sq"] == pytest.approx(0.9827, abs=5e-5)
    assert a.stationary == pytest.approx([0.389, 0.306], abs=6e-4)
    # the book's eigenvalues come from its rounded coefficients: within 5e-4 of the exact ones
    assert sorted(a.eigenvalues) == pytest.approx([-1.4147, -0.9634], abs=5e-4)
    assert a.kind == "maximum" and not a.notes
    table = a.stationary_table().set_index(["point", "factor"])
    assert table.actual["stationary", "time"] == pytest.approx(86.95, abs=5e-3)
    assert table.actual["stationary", "temp"] == pytest.approx(176.53, abs=5e-3)
    assert table.fit["stationary", "time"] == pytest.approx(80.21, abs=5e-3)
    low, high = table.ci_low["stationary", "time"], table.ci_high["stationary", "time"]
    assert low < 80.21 < high
    # inside the region and a maximum: the recommendation is the stationary point itself
    assert np.array_equal(a.recommended, a.stationary)


def test_myers_montgomery_example_7_5_box_behnken_anova():
    a = analysis(RESIN, ["A", "B", "C"])
    ss = a.fit.anova().set_index("source")
    published = {"Model": 882.48, "A": 8.00, "B": 55.12, "C": 45.13, "A^2": 200.83,
                 "B^2": 12.98, "C^2": 48.52, "A:B": 16.00, "A:C": 484.00, "B:C": 12.25,
                 "Error": 51.25, "Lack-of-Fit": 33.25, "Pure Error": 18.00, "Total": 933.73}
    for source, value in published.items():
        assert ss.adj_ss[source] == pytest.approx(value, abs=6e-3), source
    assert (ss.df["Model"], ss.df["Error"], ss.df["Lack-of-Fit"], ss.df["Pure Error"]) == (
        9, 5, 3, 2)


def test_box_behnken_saddle_outside_the_region_gives_the_constrained_optimum():
    a = analysis(RESIN, ["A", "B", "C"])
    # by hand: B = diag(-7.375, 1.875, -3.625) with off-diagonals -1, 5.5, 0.875 has
    # eigenvalues of both signs, and x_s = -B^-1 b / 2 lies outside the cube
    assert a.kind == "saddle" and np.abs(a.stationary).max() > 1
    assert any("outside the design region" in n for n in a.notes)
    # the optimum on the cube [-1, 1]^3: B = +1, C = -1 and dy/dA = 1 - 14.75 A - 2 B + 11 C = 0
    assert a.recommended == pytest.approx([-12 / 14.75, 1, -1], abs=1e-6)
    grid = np.array(list(itertools.product(np.linspace(-1, 1, 41), repeat=3)))
    assert a.fit.mean(grid).max() <= a.fit.mean(a.recommended)[0] + 1e-9
    # minimizing: brute force over the grid never beats the optimizer
    low = analysis(RESIN, ["A", "B", "C"], goal="minimize")
    assert a.fit.mean(grid).min() >= low.fit.mean(low.recommended)[0] - 1e-9


def test_a_two_level_design_with_center_points_cannot_separate_the_square_terms():
    x = np.array(list(itertools.product((-1, 1), repeat=2)) + [(0, 0)] * 3, float)
    y = np.array([1.0, 2.0, 3.0, 5.0, 4.0, 4.2, 3.9])
    assert not supports_quadratic(x)
    fit = QuadraticFit(x, ("p", "q"), y)
    assert [len(t) for t in fit.dropped] == [1] and not fit.complete  # q^2 is p^2's alias
    a = analysis(pd.DataFrame({"p": x[:, 0], "q": x[:, 1], "y": y}), ["p", "q"])
    assert a.stationary is None and "not estimable" in a.notes[0]


def test_analyze_a_csv_with_model_quadratic_writes_coefficients_and_stationary(tmp_path):
    csv = tmp_path / "chem.csv"
    CHEMICAL.to_csv(csv, index=False)
    code, out = run("analyze", csv, "--factors", "time,temp", "--response", "y",
                    "--model", "quadratic")
    assert code == 0, out
    assert "maximum" in out and "Lack-of-Fit" in out
    folder = tmp_path / "analysis"
    coef = pd.read_csv(folder / "coefficients.csv")
    assert list(coef.term) == ["Constant", "time", "temp", "time^2", "temp^2", "time:temp"]
    assert list(coef.columns) == ["term", "coef", "se_coef", "t_value", "p_value"]
    stationary = pd.read_csv(folder / "stationary.csv")
    row = stationary[(stationary.point == "stationary") & (stationary.factor == "time")].iloc[0]
    assert row.coded == pytest.approx(0.389, abs=6e-4) and row.kind == "maximum"
    assert (folder / "contour_time_temp.png").is_file()
    assert (folder / "surface_time_temp.png").is_file()
    assert pd.read_csv(folder / "prediction.csv").fit[0] == pytest.approx(80.21, abs=5e-3)


def test_model_flag_is_checked(tmp_path):
    csv = tmp_path / "chem.csv"
    CHEMICAL.to_csv(csv, index=False)
    code, out = run("analyze", csv, "--factors", "time,temp", "--response", "y",
                    "--model", "cubic")
    assert code == 2 and "--model" in out
    code, out = run("analyze", csv, "--factors", "time,temp", "--response", "y")
    assert code == 2 and "exactly two levels" in out  # a plain CSV needs --model quadratic
    assert not (tmp_path / "analysis").exists()


def test_rate_predictions_of_the_second_order_model_stay_inside_0_100():
    """Success counts on a face-centred CCD whose raw second-order OLS overshoots 100 % at the
    corner (1, 1): the predictions come from the binomial GLM of the same terms (statsmodels,
    computed here independently) and every interval lies inside 0-100 %."""
    import statsmodels.api as sm

    points = [(-1, -1), (1, -1), (-1, 1), (1, 1), (-1, 0), (1, 0), (0, -1), (0, 1), (0, 0),
              (0, 0), (0, 0)]
    table = pd.DataFrame(points, columns=["x1", "x2"])
    table["successes"] = [500, 850, 840, 1000, 700, 985, 720, 980, 930, 925, 935]
    table["episodes"] = 1000
    table["success_rate"] = table.successes / 10
    x1, x2 = table.x1.to_numpy(float), table.x2.to_numpy(float)
    X = np.column_stack([np.ones(11), x1, x2, x1**2, x2**2, x1 * x2])
    raw = X @ np.linalg.lstsq(X, table.success_rate, rcond=None)[0]
    assert raw[3] > 100  # what an unbounded fit would predict at the corner
    data = from_table(table, "t.csv", ["x1", "x2"], "success_rate", surface=True)
    result = analyze_quadratic(data, AnalysisSpec())
    glm = sm.GLM(np.column_stack([table.successes, 1000 - table.successes]), X,
                 family=sm.families.Binomial()).fit()
    for p, point in zip(result.predictions, (result.recommended, result.best_observed()[0])):
        a, b = point
        x = np.array([1, a, b, a * a, b * b, a * b])
        assert p.fit == pytest.approx(100 / (1 + np.exp(-x @ glm.params)), rel=1e-6)
        assert 0 <= p.ci[0] <= p.fit <= p.ci[1] <= 100 and 0 <= p.pi[0] and p.pi[1] <= 100
        assert "binomial GLM" in p.method
