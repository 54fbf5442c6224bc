"""The report's tables: a ``Table`` (a DataFrame with a name, a caption and column labels), its
renderings as Markdown, HTML and LaTeX (booktabs), and the study tables in a paper's layout.

Each table is written to ``tables/<name>.csv`` with the full-precision numbers and to
``tables/<name>.tex`` for ``\\input`` in a paper (needs ``\\usepackage{booktabs}``); the .tex and
the report show numbers to four significant digits, missing values as empty cells.
"""

from __future__ import annotations

import html
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from doe.design.factorial import roman
from doe.design.spec import StudySpec
from doe.design.terms import letter
from doe.stats.dataset import DEFAULT_RESPONSE, count_columns, count_prefix, is_rate
from navdoe.atomic import write_text, write_with

DIGITS = 4
_LATEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#",
                  "_": r"\_", "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}",
                  "^": r"\textasciicircum{}"}
_EXPONENT = re.compile(r"^(-?[0-9.]+)e([+-])0*([0-9]+)$")
_NEGATIVE = re.compile(r"^-[0-9.]+$")


@dataclass(frozen=True)
class Table:
    """A report table: ``frame`` holds the numbers, ``labels`` the column headings to print."""

    name: str
    caption: str
    frame: pd.DataFrame
    labels: dict[str, str] = field(default_factory=dict)

    @property
    def headings(self) -> list[str]:
        return [self.labels.get(c, str(c)) for c in self.frame.columns]

    def numeric(self) -> list[bool]:
        """Per column: True when it holds numbers (right-aligned)."""
        return [pd.api.types.is_numeric_dtype(t) and not pd.api.types.is_bool_dtype(t)
                for t in self.frame.dtypes]

    def cells(self) -> list[list[str]]:
        """Every value formatted by ``format_value``, row by row."""
        return [[format_value(v) for v in row] for row in self.frame.itertuples(index=False)]

    def write(self, folder: str | Path) -> list[Path]:
        """Write ``<name>.csv`` and ``<name>.tex`` into ``folder``; return their paths."""
        folder = Path(folder)
        csv, tex = folder / f"{self.name}.csv", folder / f"{self.name}.tex"
        write_with(csv, lambda p: self.frame.to_csv(p, index=False))
        write_text(tex, to_latex(self))
        return [csv, tex]


def format_value(value: object) -> str:
    """A cell: integers as integers, other numbers to 4 significant digits, NaN as ''."""
    if value is None or isinstance(value, float | np.floating) and math.isnan(value):
        return ""
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        if float(value).is_integer() and abs(float(value)) < 1e15:
            return str(int(value))
        return f"{float(value):.{DIGITS}g}"
    return str(value)


def latex_escape(text: str) -> str:
    """Text with LaTeX's special characters escaped."""
    return "".join(_LATEX_SPECIAL.get(ch, ch) for ch in text)


def _latex_cell(text: str) -> str:
    """A formatted cell in LaTeX: exponents as powers of ten, a true minus sign."""
    m = _EXPONENT.match(text)
    if m:
        mantissa, sign, power = m.groups()
        return f"${mantissa} \\times 10^{{{'-' if sign == '-' else ''}{power}}}$"
    if _NEGATIVE.match(text):
        return f"$-${text[1:]}"
    return latex_escape(text)


def to_latex(table: Table) -> str:
    """A ``table`` float with a booktabs ``tabular``, caption and label ``tab:<name>``."""
    align = "".join("r" if n else "l" for n in table.numeric())
    lines = [
        r"\begin{table}[htbp]",
        r"  \centering",
        f"  \\caption{{{latex_escape(table.caption)}}}",
        f"  \\label{{tab:{table.name}}}",
        f"  \\begin{{tabular}}{{{align}}}",
        r"    \toprule",
        "    " + " & ".join(latex_escape(h) for h in table.headings) + r" \\",
        r"    \midrule",
        *("    " + " & ".join(_latex_cell(c) for c in row) + r" \\" for row in table.cells()),
        r"    \bottomrule",
        r"  \end{tabular}",
        r"\end{table}",
    ]
    return "\n".join(lines) + "\n"


def to_markdown(table: Table) -> str:
    """A GitHub-flavoured pipe table (numbers right-aligned)."""
    def row(cells: list[str]) -> str:
        return "| " + " | ".join(c.replace("|", r"\|") for c in cells) + " |"

    rule = "|" + "|".join("---:" if n else ":---" for n in table.numeric()) + "|"
    return "\n".join([row(table.headings), rule, *(row(r) for r in table.cells())])


def to_html(table: Table) -> str:
    """An HTML ``<table>`` (numbers right-aligned through the ``num`` class)."""
    numeric = table.numeric()

    def row(tag: str, cells: list[str]) -> str:
        return "<tr>" + "".join(f'<{tag}{" class=num" if n else ""}>{html.escape(c)}</{tag}>'
                                for c, n in zip(cells, numeric)) + "</tr>"

    body = "\n".join(row("td", r) for r in table.cells())
    head = row("th", table.headings)
    return f"<table>\n<thead>{head}</thead>\n<tbody>\n{body}\n</tbody>\n</table>"


# -- the study's tables ------------------------------------------------------------------------

def factors_table(spec: StudySpec) -> Table:
    """Factor letters, names, config keys and levels."""
    frame = pd.DataFrame([{"letter": letter(j), "factor": name, "path": f.path, "low": f.low,
                           "high": f.high} for j, (name, f) in enumerate(spec.factors.items())])
    return Table("factors", f"Factors of study {spec.name} and their levels", frame,
                 {"letter": "", "factor": "Factor", "path": "Config key", "low": "Low",
                  "high": "High"})


def aliases_table(spec: StudySpec) -> Table | None:
    """Alias chains up to three-factor interactions of a regular fraction (else None)."""
    design = spec.two_level_design
    if design.kind != "fractional":
        return None
    return Table("aliases", f"Alias structure of the resolution {roman(design.resolution)} "
                 "fraction (up to three-factor interactions)", design.alias_table(3),
                 {"effect": "Effect", "aliases": "Aliased with"})


def design_table(design: pd.DataFrame) -> Table:
    """design.csv as it is."""
    labels = {"std_order": "Std order", "run_order": "Run order", "block": "Block",
              "center_point": "Center point"}
    labels |= {c: f"{c.removesuffix('_coded')} (coded)" for c in design.columns
               if c.endswith("_coded")}
    return Table("design", "Design in standard order with the randomized run order", design,
                 labels)


METRICS = {"spl": "SPL", "mean_time_to_goal": "Time to goal (s)",
           "mean_min_clearance": "Min clearance (m)", "mean_smoothness": "Smoothness (rad/s)"}
"""Navigation metrics of eval.csv (means over its episodes) the results table shows."""


def _pooled(rows: pd.DataFrame, metrics: list[str]) -> dict[str, float]:
    """One policy's evaluation repeats pooled: mean success rate, the Wilson 95% interval of all
    its episodes (%), and the mean of each navigation metric over the repeats."""
    from agent.evaluate import wilson_interval

    low, high = wilson_interval(int(rows.successes.sum()), int(rows.episodes.sum()))
    return {"success_rate_mean": float(rows.success_rate.mean()), "wilson_low": 100 * low,
            "wilson_high": 100 * high, **{m: float(rows[m].mean()) for m in metrics}}


def results_table(results: pd.DataFrame, factors: list[str],
                  baselines: pd.DataFrame | None = None,
                  response: str = DEFAULT_RESPONSE) -> Table:
    """One row per trained agent (std_order, seed), in standard order: factor levels, the success
    rate (%) of each evaluation repeat, their mean, the Wilson interval of all its episodes and
    the navigation metrics results.csv has; the analysed ``response`` where it is another column
    (with its Wilson interval for a probe's rate: ``agent_values``); then a row per baseline
    (``baselines``, rows as baselines.csv holds them) on the same protocol."""
    keys = ["std_order", "seed"]
    groups = results.sort_values([*keys, "repeat"]).groupby(keys, sort=True)
    rates = groups["success_rate"].apply(list)
    width = int(groups.size().max())
    extra = [c for c in ("block",) if c in results.columns]
    metrics = [m for m in METRICS if m in results.columns]
    frame = groups[["run_order", *extra, *factors]].first().reset_index()
    for r in range(width):
        frame[f"success_rate_{r + 1}"] = [v[r] if r < len(v) else math.nan for v in rates]
    pooled = pd.DataFrame([_pooled(rows, metrics) for _, rows in groups])
    frame = pd.concat([frame, pooled], axis=1)
    other = response != DEFAULT_RESPONSE and response in results.columns
    analysed: list[str] = []
    if other:
        values = agent_values(results, response).loc[list(zip(frame.std_order, frame.seed))]
        analysed = [response, *(f"{response}_{b}" for b in ("low", "high")
                                if values[b].notna().any())]
        for column, source in zip(analysed, ("value", "low", "high")):
            frame[column] = values[source].to_numpy()
    one_seed = frame.groupby("std_order").size().max() == 1
    policy = [] if baselines is None else ["policy"]
    if baselines is not None:
        frame.insert(0, "policy", "agent")
        others = []
        for label, rows in baselines.groupby("baseline", sort=False):
            repeats = list(rows.success_rate)
            others.append({"policy": label, **{f"success_rate_{r + 1}": v for r, v in
                                               enumerate(repeats[:width])},
                           **_pooled(rows, metrics)})
        frame = pd.concat([frame, pd.DataFrame(others)], ignore_index=True)
    columns = [*policy, "std_order", "run_order", *([] if one_seed else ["seed"]), *extra,
               *factors, *(f"success_rate_{r + 1}" for r in range(width)), "success_rate_mean",
               "wilson_low", "wilson_high", *metrics, *analysed]
    labels = {"policy": "Policy", "std_order": "Std order", "run_order": "Run order",
              "seed": "Seed", "block": "Block", "success_rate_mean": "Mean (%)",
              "wilson_low": "Wilson low (%)", "wilson_high": "Wilson high (%)", **METRICS}
    labels |= {f"success_rate_{r + 1}": f"Repeat {r + 1} (%)" for r in range(width)}
    unit = " (%)" if is_rate(response) else ""
    labels |= dict(zip(analysed, (f"{response}{unit}", f"{response} low{unit}",
                                  f"{response} high{unit}")))
    episodes = int(results["episodes"].iloc[0])
    beside = ("; below them the baselines on the same protocol (study seed), which have no "
              "design point" if baselines is not None else "")
    named = ", ".join(METRICS[m] for m in metrics)
    caption = (f"success_rate (%) of each trained agent in each of its {width} evaluation "
               f"repeats of {episodes} episodes, their mean"
               + (" (the analysed response)" if response == DEFAULT_RESPONSE else "")
               + " and the Wilson 95% interval of all its episodes"
               + (f", the means of {named}" if metrics else ""))
    if other:
        caption += (f", and the analysed response {response}"
                    + (" with the Wilson 95% interval of its episodes" if len(analysed) > 1
                       else ""))
    return Table("results", caption + beside, frame[columns], labels)


def agent_values(results: pd.DataFrame, response: str) -> pd.DataFrame:
    """Per agent (index: std_order, seed) its ``response`` (``value``) and, for a success rate,
    the Wilson 95% interval of its episodes (``low``, ``high``; NaN for another response):
    success_rate as the mean of its evaluation repeats (all their episodes), a probe's rate as
    its own (its counts are on each of its rows)."""
    from agent.evaluate import wilson_interval

    counts = count_columns(response)
    if counts is not None and not set(counts) <= set(results.columns):
        counts = None  # a rate without its counts: no interval
    rows = []
    for (std_order, seed), agent in results.groupby(["std_order", "seed"], sort=True):
        low = high = math.nan
        if counts is None:
            value = float(agent[response].mean())
        else:
            successes, episodes = counts
            own = count_prefix(response) != ""  # a probe's counts, the same on every row
            s = int(agent[successes].iloc[0] if own else agent[successes].sum())
            e = int(agent[episodes].iloc[0] if own else agent[episodes].sum())
            value = float(agent[response].iloc[0] if own else agent[response].mean())
            low, high = (100 * b for b in wilson_interval(s, e))
        rows.append({"std_order": std_order, "seed": seed, "value": value, "low": low,
                     "high": high})
    return pd.DataFrame(rows).set_index(["std_order", "seed"])


def trainer_results_table(results: pd.DataFrame, spec: StudySpec, responses: list[str]
                          ) -> Table:
    """results.csv of a ``trainer:`` study: one row per job (std_order, replicate) with its
    factor levels and every response its function returned, in standard order."""
    extra = [c for c in ("block", "center_point") if c in results.columns]
    frame = results.sort_values(["std_order", "replicate"])[
        ["std_order", "run_order", "replicate", "seed", *extra, *spec.factor_names, *responses]]
    labels = {"std_order": "Std order", "run_order": "Run order", "replicate": "Replicate",
              "seed": "Seed", "block": "Block", "center_point": "Center point"}
    return Table("results", f"Responses of each job: one call of {spec.trainer} at the design "
                 "point's factor levels with the job's seed", frame.reset_index(drop=True),
                 labels)


ANALYSIS_TABLES: dict[str, tuple[str, dict[str, str]]] = {
    "effects": ("Estimated effects and coefficients of {response} (coded units)",
                {"term": "Term", "effect": "Effect", "coef": "Coef", "se_coef": "SE Coef",
                 "t_value": "T", "p_value": "P"}),
    "anova": ("Analysis of variance of {response}",
              {"source": "Source", "df": "DF", "adj_ss": "Adj SS", "adj_ms": "Adj MS",
               "f_value": "F", "p_value": "P"}),
    "model_summary": ("Model summary of {response}",
                      {"s": "S", "r_sq": "R-sq", "r_sq_adj": "R-sq(adj)",
                       "r_sq_pred": "R-sq(pred)"}),
    "coefficients": ("Coded coefficients of the second-order model of {response} with their "
                     "standard errors (SE), t statistics and p-values",
                     {"term": "Term", "coef": "Coef", "se_coef": "SE Coef", "t_value": "T",
                      "p_value": "P"}),
    "stationary": ("The stationary point of the fitted surface and the optimum on the design "
                   "region, coded and actual, with the predicted {response} and its 95% "
                   "confidence (CI) and prediction (PI) intervals",
                   {"point": "Point", "factor": "Factor", "coded": "Coded", "actual": "Actual",
                    "kind": "Kind", "inside_region": "In region", "fit": "Fit",
                    "ci_low": "CI low", "ci_high": "CI high", "pi_low": "PI low",
                    "pi_high": "PI high"}),
    "canonical": ("Canonical analysis of {response}: the eigenvalues of the second-order part B "
                  "and their eigenvectors (the canonical axes, one coded component per factor)",
                  {"eigenvalue": "Eigenvalue"}),
    "lenth": ("Lenth's pseudo standard error (PSE), margin of error (ME) and simultaneous "
              "margin of error (SME) of the effects on {response}",
              {"pse": "PSE", "me": "ME", "sme": "SME", "alpha": "alpha"}),
    "variance": ("Variance components of {response}",
                 {"component": "Component", "df": "DF", "variance": "Variance",
                  "std_dev": "Std dev", "mean_square": "Mean square"}),
    "glm": ("Binomial GLM (logit link) of the successes behind {response} (by Firth's "
            "penalised likelihood where maximum likelihood separates: see the notes)",
            {"term": "Term", "coef": "Coef", "odds_ratio": "Odds ratio", "se_coef": "SE Coef",
             "z_value": "Z", "p_value": "P", "ci_low": "95% CI low", "ci_high": "95% CI high"}),
    "recommended": ("Recommended settings: the factors of the final model of {response} at its "
                    "best corner (per the analysis goal), the others at mid-range; beside them the "
                    "best observed design point and its observed mean",
                    {"factor": "Factor", "value": "Value", "coded": "Coded", "active": "Active",
                     "aliased_with": "Aliased with", "best_observed_value": "Best observed",
                     "best_observed_coded": "Coded", "best_observed_mean": "Observed mean",
                     "best_observed_units": "Units"}),
    "prediction": ("Predicted {response} at the recommended settings and at the best observed "
                   "design point with confidence (CI) and prediction (PI) intervals",
                   {"point": "Point", "response": "Response", "method": "Intervals from",
                    "fit": "Fit", "ci_low": "CI low",
                    "ci_high": "CI high", "pi_low": "PI low", "pi_high": "PI high",
                    "level": "Level", "df": "DF", "terms": "Model"}),
}
"""analysis/<name>.csv files the report shows: caption (``{response}``: the analysed response's
name) and column headings."""

PREDICTION_COLUMNS = ("point", "response", "method", "fit", "ci_low", "ci_high", "pi_low",
                      "pi_high", "level", "df", "terms")


def analysis_table(name: str, frame: pd.DataFrame, caption: str | None = None,
                   response: str = "the response") -> Table:
    """An analysis/<name>.csv file as a report table (prediction.csv: its response-scale part),
    with its caption (or ``caption``) naming the analysed ``response``."""
    default, labels = ANALYSIS_TABLES[name]
    if name == "prediction":
        frame = frame[[c for c in PREDICTION_COLUMNS if c in frame.columns]]
    return Table(name, (caption or default).format(response=response), frame, labels)
