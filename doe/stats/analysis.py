"""`doe analyze`: effects, ANOVA, Lenth's method, a binomial GLM and the recommended settings.

The steps, on the units of a ``doe.stats.dataset.Dataset`` (one per trained agent for a study):

1. Response: the unit mean, optionally transformed (``logit``: the empirical logit
   log((S + 0.5) / (N - S + 0.5)) when success counts are known; ``arcsine``: asin(sqrt(p))).
2. Model: every estimable term up to ``max_order`` (aliased terms dropped, as Minitab does),
   plus blocks and the center-point (curvature) term. With error degrees of freedom the terms
   are judged by t tests on the error mean square; without (an unreplicated design), by
   Lenth's pseudo standard error: se(coef) = PSE / 2, t = effect / PSE on m / 3 df, which
   flags exactly the effects beyond Lenth's margin of error ME.
3. ``reduce``: hierarchical backward elimination at ``alpha`` (starting, for an unreplicated
   design, from the Lenth-active terms and the terms they contain).
4. Active terms (p < alpha) and the terms they contain form the final model; its factors are
   set to the corner that maximizes (``goal: minimize``: minimizes) the fitted response, the
   others (which the fit does not depend on) to mid-range. Beside it stands the best observed
   design point. Both get a prediction from the final model with 95% confidence and prediction
   intervals (the final model pools the inactive terms into its error, so it has error df even
   when the full model has not); for rates the intervals come from the quasi-binomial GLM and
   stay inside 0-100 % (``doe.stats.prediction``).
5. With success counts, a binomial GLM (logit link) of the reported model's terms (of the final
   model's when the reported one is saturated); its dispersion is max(1, Pearson chi2 / df), so
   training-to-training overdispersion widens the standard errors.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from functools import cached_property, partial
from pathlib import Path
from typing import Any, cast

import numpy as np
import pandas as pd
from scipy import stats

from doe.design.spec import AnalysisSpec as Options  # the spec's section; CLI flags override it
from doe.design.terms import Term, candidate_terms, term_label
from doe.stats.binomial import FIRTH, binomial_glm
from doe.stats.dataset import Dataset, is_rate
from doe.stats.model import Fit, Frame, block_columns, closure
from doe.stats.prediction import BEST_OBSERVED, RECOMMENDED, Prediction
from doe.stats.prediction import back_transform as back_transform  # re-exported
from navdoe.atomic import write_text, write_with

PREDICTION_LEVEL = 0.95


@dataclass(frozen=True)
class Lenth:
    """Lenth's (1989) pseudo standard error and margins of error for m effects."""

    pse: float
    me: float
    sme: float
    alpha: float
    m: int

    @property
    def df(self) -> float:
        """Degrees of freedom of the reference t distribution: m / 3."""
        return self.m / 3


def lenth(effects: np.ndarray, alpha: float = 0.05) -> Lenth:
    """s0 = 1.5 median|c|, PSE = 1.5 median{|c| : |c| < 2.5 s0}, ME and SME on m/3 df."""
    a = np.abs(np.asarray(effects, float))
    m = len(a)
    s0 = 1.5 * np.median(a)
    pse = 1.5 * np.median(a[a < 2.5 * s0]) if np.any(a < 2.5 * s0) else s0
    d = m / 3
    me = stats.t.ppf(1 - alpha / 2, d) * pse
    sme = stats.t.ppf((1 + (1 - alpha) ** (1 / m)) / 2, d) * pse
    return Lenth(float(pse), float(me), float(sme), alpha, m)


def transform_response(data: Dataset, how: str) -> tuple[np.ndarray, str]:
    """The analysed response and its label; ValueError when the transform does not apply."""
    if how == "none":
        return data.y.copy(), data.response
    p = data.y / 100 if data.percent else data.y
    if np.any((p < 0) | (p > 1)):
        raise ValueError(f"proportions in [0, 1] or percentages in [0, 100] for --transform {how}")
    if how == "arcsine":
        return np.arcsin(np.sqrt(p)), f"arcsine({data.response})"
    if data.successes is not None:
        s, n = data.successes, data.trials
        return np.log((s + 0.5) / (n - s + 0.5)), f"logit({data.response})"
    if np.any((p <= 0) | (p >= 1)):
        raise ValueError("proportions strictly between 0 and 1 for --transform logit without "
                         "success counts (use --transform arcsine)")
    return np.log(p / (1 - p)), f"logit({data.response})"


@dataclass
class Analysis:
    """Everything `doe analyze` reports."""

    data: Dataset
    options: Options
    label: str
    y: np.ndarray
    fit: Fit
    effects: pd.DataFrame
    lenth: Lenth | None
    final: Fit
    recommended: pd.DataFrame
    predictions: list[Prediction]
    aliased: dict[str, str | None] = field(default_factory=dict)
    glm: pd.DataFrame | None = None
    glm_summary: dict[str, Any] | None = None
    variance: pd.DataFrame | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def factors(self) -> tuple[str, ...]:
        """Factor names."""
        return self.data.factors

    def term_effects(self) -> pd.DataFrame:
        """Rows of ``effects`` for factorial terms only (no constant, blocks or curvature)."""
        return self.effects[self.effects.effect.notna()]

    def active_terms(self) -> list[str]:
        """Terms of the reported model with p < alpha, largest |effect| first."""
        e = self.term_effects()
        e = e[e.p_value < self.options.alpha]
        return list(e.reindex(e.effect.abs().sort_values(ascending=False).index).term)

    @cached_property
    def predictor(self) -> Callable[[np.ndarray], Prediction]:
        """The final model's prediction, with its intervals, at a coded point."""
        predict = bounded_predictor(self.data, self.final, self.options)
        return lambda point: predict(np.asarray(point, float), RECOMMENDED)

    def active_factors(self) -> list[int]:
        """Indices of the factors the final model depends on."""
        return sorted({i for t in self.final.terms for i in t})

    @property
    def prediction(self) -> pd.DataFrame:
        """prediction.csv: the prediction at the recommendation, then at the best observed point."""
        return pd.DataFrame([p.row() for p in self.predictions])

    def anova(self) -> pd.DataFrame:
        """ANOVA table of the reported model."""
        return self.fit.anova()

    def model_summary(self) -> dict[str, float]:
        """S, R-sq, R-sq(adj), R-sq(pred) of the reported model."""
        return self.fit.summary()

    def write(self, folder: str | Path) -> list[Path]:
        """Write the CSV reports into ``folder`` (``analysis/``); return their paths."""
        folder = Path(folder)
        tables = {
            "effects.csv": self.effects,
            "anova.csv": self.anova(),
            "model_summary.csv": pd.DataFrame([self.model_summary()]),
            "recommended.csv": self.recommended,
            "prediction.csv": self.prediction,
        }
        if self.lenth is not None:
            tables["lenth.csv"] = pd.DataFrame([{"pse": self.lenth.pse, "me": self.lenth.me,
                                                 "sme": self.lenth.sme, "alpha": self.lenth.alpha}])
        if self.glm is not None:
            tables["glm.csv"] = self.glm
        if self.variance is not None:
            tables["variance.csv"] = self.variance
        return write_tables(folder, tables, self.notes)


def write_tables(folder: Path, tables: dict[str, pd.DataFrame], notes: list[str]) -> list[Path]:
    """Write each table as ``folder/<name>`` and the notes as notes.txt (removed when there are
    none); return the paths written."""
    paths = []
    for name, table in tables.items():
        path = folder / name
        write_with(path, partial(table.to_csv, index=False))
        paths.append(path)
    text = folder / "notes.txt"
    if notes:
        write_text(text, "".join(f"{n}\n" for n in notes))
        paths.append(text)
    else:
        text.unlink(missing_ok=True)
    return paths


def analyze(data: Dataset, options: Options) -> Analysis:
    """Run the whole analysis of ``data`` (ValueError for a transform that does not apply)."""
    y, label = transform_response(data, options.transform)
    frame = Frame(data.coded, data.factors, data.block)
    allowed, dropped = frame.estimable(candidate_terms(len(data.factors), options.max_order))
    names = data.factors
    aliased = {term_label(t, names): (term_label(u, names) if u else None)
               for t, u in dropped.items()}
    fit = Fit(frame, allowed, y)
    screen = _lenth_of(fit, options.alpha) if fit.df_resid == 0 and allowed else None
    if options.reduce:
        fit = _reduce(frame, allowed, y, fit, screen, options.alpha)
    lenth_used = screen if fit.df_resid == 0 else None
    effects = _effects_table(fit, lenth_used)
    p_value = effects.set_index("term").p_value
    significant = [t for t in fit.terms if p_value[term_label(t, names)] < options.alpha]
    final = Fit(frame, closure(significant, fit.terms), y)
    recommended, predictions = _recommend(data, final, options)
    analysis = Analysis(data, options, label, y, fit, effects, screen, final, recommended,
                        predictions, aliased)
    glm_model = fit if fit.df_resid > 0 else final
    analysis.glm, analysis.glm_summary = _glm(data, glm_model, analysis.notes)
    analysis.variance = _variance(data)
    analysis.notes[:0] = _notes(data, analysis)
    return analysis


def _lenth_of(fit: Fit, alpha: float) -> Lenth:
    return lenth(2 * fit.coef[fit.effect_columns()], alpha)


def _effects_table(fit: Fit, screen: Lenth | None) -> pd.DataFrame:
    table = fit.coefficients()
    if screen is not None:
        rows = table.effect.notna()
        se = screen.pse / 2
        table.loc[rows, "se_coef"] = se
        table.loc[rows, "t_value"] = table.loc[rows, "coef"] / se
        table.loc[rows, "p_value"] = 2 * stats.t.sf(np.abs(table.loc[rows, "t_value"]), screen.df)
    return table


def _reduce(frame: Frame, allowed: list[Term], y: np.ndarray, fit: Fit,
            screen: Lenth | None, alpha: float) -> Fit:
    """Hierarchical backward elimination: drop the least significant removable term at a time."""
    terms = list(allowed)
    if screen is not None:
        effects = 2 * fit.coef[fit.effect_columns()]
        terms = closure([t for t, e in zip(fit.terms, effects) if abs(e) > screen.me], allowed)
    while True:
        fit = Fit(frame, terms, y)
        if fit.df_resid == 0 or not terms:
            return fit
        p = _effects_table(fit, None).set_index("term").p_value
        removable = [t for t in terms if not any(t < u for u in terms)]
        worst = max(removable, key=lambda t: p[term_label(t, frame.factors)])
        if p[term_label(worst, frame.factors)] <= alpha:
            return fit
        terms.remove(worst)


def _recommend(data: Dataset, final: Fit, options: Options
               ) -> tuple[pd.DataFrame, list[Prediction]]:
    """The corner that optimizes the final model's fit (per ``options.goal``) and the best
    observed design point, each with its prediction.

    The model's factors are searched over all their corners (exact: a multilinear model on a
    box takes its extremes at corners); factors outside the model do not change the fit and stay
    at mid-range. Ties go to the lower levels (the first factor's first).
    """
    sign = 1.0 if options.goal == "maximize" else -1.0
    k = len(data.factors)
    model = sorted({i for t in final.terms for i in t})
    corners = np.zeros((2 ** len(model), k))
    corners[:, model] = list(itertools.product((-1.0, 1.0), repeat=len(model)))
    values = sign * final.result.predict(final.rows(corners))
    best = corners[int(np.argmax(values >= values.max() - 1e-9))].copy()
    aliases = _aliased_factors(data)
    for j, (i, sign_ij) in aliases.items():
        best[j] = sign_ij * best[i]  # a factor aliased with another moves with it
    setting = data.settings()
    means = np.bincount(setting, data.y) / np.bincount(setting)
    top = int(np.argmax(sign * means >= (sign * means).max() - 1e-9))
    observed = data.coded[np.flatnonzero(setting == top)[0]]
    recommended = pd.DataFrame({
        "factor": data.factors,
        "value": [data.actual(j, best[j]) for j in range(k)],
        "coded": best,
        "active": [j in model for j in range(k)],
        "aliased_with": [data.factors[aliases[j][0]] if j in aliases else "" for j in range(k)],
        "best_observed_value": [data.actual(j, observed[j]) for j in range(k)],
        "best_observed_coded": observed,
        "best_observed_mean": float(means[top]),
        "best_observed_units": int(np.sum(setting == top)),
    })
    predict = bounded_predictor(data, final, options)
    return recommended, [predict(best, RECOMMENDED), predict(observed, BEST_OBSERVED)]


def _aliased_factors(data: Dataset) -> dict[int, tuple[int, float]]:
    """Factors whose levels equal an earlier factor's up to sign: j -> (that factor, the sign)."""
    out: dict[int, tuple[int, float]] = {}
    x = data.coded
    for j in range(x.shape[1]):
        for i in range(j):
            if i not in out and np.array_equal(np.abs(x[:, i]), np.abs(x[:, j])):
                sign = float(np.sign(x[:, i] @ x[:, j]))
                if sign and np.array_equal(x[:, j], sign * x[:, i]):
                    out[j] = (i, sign)
                    break
    return out


def bounded_predictor(data: Dataset, final: Fit, options: Options
               ) -> Callable[[np.ndarray, str], Prediction]:
    """Predictions of the final model (any ``Fit``: two-level or second-order) at coded points,
    bounded for rates.

    Rates (success counts known, no transform): the quasi-binomial GLM (logit link) of the final
    model's terms (Firth's where maximum likelihood separates; OLS of the empirical logits
    where neither converges). A success_rate
    without counts: OLS of arcsin(sqrt(p)). Otherwise OLS on the analysed scale.
    """
    terms = " + ".join(term_label(t, final.design.factors) for t in final.terms) or "(constant)"
    common: dict[str, Any] = {"response": data.response, "percent": data.percent,
                              "level": PREDICTION_LEVEL, "terms": terms}
    if np.ptp(data.y) == 0:
        return lambda point, name: Prediction(
            name, scale=data.response, method="constant response: nothing to predict",
            link="none", fit_scale=float(data.y[0]) + 0.0, se_fit_scale=math.nan,
            unit_var_scale=math.nan, df=final.df_resid, constant=True, **common)
    how, fit = options.transform, final
    if how == "none" and data.successes is not None:
        assert data.trials is not None  # a dataset has trials with its successes
        glm = binomial_glm(data.successes, data.trials, final.X)
        if glm is not None:
            episodes = float(np.mean(data.trials))
            method = (f"binomial GLM (logit link) by {glm.method}, dispersion "
                      f"{glm.dispersion:.4g} = max(1, Pearson chi2 / df), t on {glm.df_resid} "
                      "df; new agents: beta of the model's mean and variance")

            def at_glm(point: np.ndarray, name: str) -> Prediction:
                x = final.rows(point)[0]
                eta = float(x @ glm.params)
                mu = 1 / (1 + math.exp(-eta))
                return Prediction(name, scale=f"logit({data.response})", method=method,
                                  link="logit", fit_scale=eta,
                                  se_fit_scale=math.sqrt(float(x @ glm.cov @ x)),
                                  unit_var_scale=glm.dispersion / (episodes * mu * (1 - mu)),
                                  df=float(glm.df_resid), constant=False, new_unit="beta",
                                  **common)
            return at_glm
        how = "logit"
    elif how == "none" and is_rate(data.response):
        how = "arcsine"
    if how != options.transform:
        y, _ = transform_response(data, how)
        fit = final.refit(y)
    method = (f"OLS of {how}({data.response}), t on {fit.df_resid} df" if how != "none"
              else f"OLS, t on {fit.df_resid} df")
    if how == "logit" and options.transform == "none":
        method += " (empirical logits: the binomial GLM did not converge)"

    def at_ols(point: np.ndarray, name: str) -> Prediction:
        eta, se = fit.predict(point)
        return Prediction(name, scale=data.response if how == "none" else f"{how}({data.response})",
                          method=method, link=how, fit_scale=eta, se_fit_scale=se,
                          unit_var_scale=fit.mse, df=fit.df_resid, constant=False, **common)
    return at_ols


def _glm(data: Dataset, fit: Fit, notes: list[str]
         ) -> tuple[pd.DataFrame | None, dict[str, Any] | None]:
    """Binomial GLM (logit) of successes out of episodes on the columns of ``fit``
    (doe.stats.binomial: Firth's method where maximum likelihood separates)."""
    if data.successes is None:
        return None, None
    assert data.trials is not None  # a dataset has trials with its successes
    glm = binomial_glm(data.successes, data.trials, fit.X)
    if glm is None:
        notes.append("binomial GLM skipped: neither maximum likelihood nor Firth's penalised "
                     "likelihood converged")
        return None, None
    if glm.method == FIRTH:
        notes.append("binomial GLM by Firth's penalised likelihood (as R's logistf): the model "
                     "fits some 0% or 100% success rates exactly (separation), where maximum "
                     "likelihood's coefficients are unbounded; its p-values are penalised "
                     "likelihood ratio tests and its intervals profile penalised likelihood "
                     "intervals, both scaled by the dispersion")
    if glm.df_resid == 0:
        notes.append("binomial GLM has no residual df: its standard errors treat episodes as "
                     "independent trials and ignore training-to-training variation")
    table = pd.DataFrame({"term": fit.names, "coef": glm.params,
                          "odds_ratio": np.exp(glm.params), "se_coef": glm.bse,
                          "z_value": glm.z_values, "p_value": glm.p_values,
                          "ci_low": glm.ci_low, "ci_high": glm.ci_high})
    summary = {"deviance": glm.deviance, "pearson_chi2": glm.pearson_chi2,
               "df_resid": glm.df_resid, "dispersion": glm.dispersion, "method": glm.method}
    return table, summary


def _variance(data: Dataset) -> pd.DataFrame | None:
    """Seed-to-seed and evaluation-repeat variance of a study's response (nested components).

    Between trainings: the residual mean square of the agents' means around their design
    setting's mean (adjusted for blocks); it estimates seed variance + repeat variance / r.
    """
    if not data.trainings or data.repeats is None:
        return None
    assert data.within_ss is not None  # a study's dataset has its within-agent sum of squares
    rows = []
    df_w = int(np.sum(data.repeats - 1))
    s2_w = data.within_ss / df_w if df_w > 0 else math.nan
    setting = data.settings()
    cells = (setting[:, None] == np.arange(setting.max() + 1)).astype(float)
    blocks, _ = block_columns(data.block)
    X = np.column_stack([cells, blocks]) if blocks.size else cells
    coef, *_ = np.linalg.lstsq(X, data.y, rcond=None)
    df_b = data.n - int(np.linalg.matrix_rank(X))
    if df_b > 0:
        s2_b = float(np.sum((data.y - X @ coef) ** 2)) / df_b
        seed = max(0.0, s2_b - (s2_w / float(np.mean(data.repeats)) if df_w > 0 else 0.0))
        rows.append({"component": "training seed", "df": df_b, "variance": seed,
                     "std_dev": math.sqrt(seed), "mean_square": s2_b})
    if df_w > 0:
        rows.append({"component": "evaluation repeat", "df": df_w, "variance": s2_w,
                     "std_dev": math.sqrt(s2_w), "mean_square": s2_w})
    return pd.DataFrame(rows) if rows else None


def _notes(data: Dataset, a: Analysis) -> list[str]:
    """Warnings a reader of the results must see."""
    out = [f"factor {row.factor} is fully aliased with {row.aliased_with} (the same column of "
           f"levels up to sign): their effects cannot be told apart, and {row.factor} moves "
           f"with {row.aliased_with} in the recommendation"
           for row in cast(Iterator[Any], a.recommended.itertuples()) if row.aliased_with]
    if np.ptp(data.y) == 0:
        out.append(f"the response is constant ({data.y[0]:g} in every run): no effect can be "
                   "estimated; widen the factor ranges or change the base settings")
    if data.trainings and data.repeats is not None and data.repeats.max() > 1:
        if len(np.unique(data.settings())) == data.n:
            out.append(
                f"pseudo-replication: each design point has one trained agent; its "
                f"{int(data.repeats.max())} evaluation repeats measure that one agent and are "
                "averaged, not used as replicates (the error term would then ignore "
                "seed-to-seed variance). Effects are judged "
                + ("with Lenth's method" if a.lenth is not None
                   else "on the pooled higher-order terms")
                + "; add training seeds (design.replicates) for a real error term.")
    if data.planned is not None and data.n < data.planned:
        out.append(f"incomplete study: results for {data.n} of {data.planned} trainings")
    curv = a.anova().set_index("source")
    if "Curvature" in curv.index and curv["p_value"]["Curvature"] < a.options.alpha:
        out.append("curvature is significant: the best setting may lie inside the region, not at "
                   "a corner; consider a response-surface follow-up")
    if a.fit.df_resid == 0 and a.lenth is None:
        out.append("no error degrees of freedom and no factorial terms to judge")
    return out
