"""How long `doe analyze` takes, against statsmodels OLS + Type III ANOVA on the same data.

    .venv/bin/python bench/bench_stats.py

Prints, per case, the median time of our whole analysis (``doe.stats.analysis.analyze``:
estimability, fit, every adjusted sum of squares, Lenth, recommendation, GLM), of the baseline
(statsmodels ``ols`` formula fit + ``anova_lm(typ=3)``; the fit alone for a saturated model,
where statsmodels has no ANOVA), the speed-up (baseline time / ours), and the time to draw and
encode the six plots.
"""

from __future__ import annotations

import io
import statistics
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import statsmodels.formula.api as smf
from statsmodels.stats.anova import anova_lm

from doe.design.factorial import full_factorial
from doe.design.spec import StudySpec
from doe.run.jobs import study_jobs
from doe.stats.analysis import Options, analyze
from doe.stats.dataset import from_results, from_table
from doe.stats.plots import draw_plots

STUDIES = Path(__file__).resolve().parents[1] / "studies"


def median_time(fn, repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def study_results(name: str, rng: np.random.Generator) -> tuple[StudySpec, pd.DataFrame]:
    spec = StudySpec.load(STUDIES / f"{name}.yaml")
    rows = []
    runs = spec.runs.set_index("std_order")
    for job in study_jobs(spec):
        coded = runs.loc[job.std_order, [f"{n}_coded" for n in spec.factor_names]].to_numpy()
        rate = 50 + 10 * coded[0] - 6 * coded[2] + 4 * coded[0] * coded[3] + rng.normal(0, 3)
        for repeat in range(spec.base_config.eval.repeats):
            succ = int(np.clip(rate + rng.normal(0, 1), 0, 100) * 10)
            rows.append({"std_order": job.std_order, "run_order": job.run_order, **job.levels,
                         "seed": job.seed, "repeat": repeat, "episodes": 1000,
                         "successes": succ, "success_rate": succ / 10})
    return spec, pd.DataFrame(rows)


def main() -> None:
    rng = np.random.default_rng(0)
    cases = []
    for name in ("paper", "robust"):
        spec, results = study_results(name, rng)
        cases.append((f"{name} ({spec.trainings} trainings)", from_results(results, "bench", spec)))
    X = full_factorial([f"x{i}" for i in range(7)]).matrix
    table = pd.DataFrame(X, columns=[f"x{i}" for i in range(7)]).assign(y=rng.normal(size=128))
    cases.append(("2^7 unreplicated (127 terms)", from_table(table, "bench", list(table)[:7], "y")))

    print(f"{'case':32} {'analyze':>9} {'statsmodels':>12} {'speed-up':>9} {'plots':>7}")
    for label, data in cases:
        result = analyze(data, Options())
        frame = pd.DataFrame(data.coded, columns=list(data.factors)).assign(y=data.y)
        formula = "y ~ " + " + ".join(result.term_effects().term)  # the same estimable terms
        saturated = result.fit.df_resid == 0

        def baseline(frame=frame, formula=formula, saturated=saturated) -> None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                fit = smf.ols(formula, frame).fit()
                if not saturated:
                    anova_lm(fit, typ=3)

        ours = median_time(lambda data=data: analyze(data, Options()))
        base = median_time(baseline)

        def plots(result=result) -> None:
            for fig in draw_plots(result).values():
                fig.savefig(io.BytesIO(), format="png", dpi=110)

        plot_time = median_time(plots, repeats=1)
        print(f"{label:32} {ours * 1e3:7.1f}ms {base * 1e3:10.1f}ms {base / ours:9.2f} "
              f"{plot_time:6.2f}s")


if __name__ == "__main__":
    main()
