"""Two runs of one study with different study seeds, side by side.

    .venv/bin/python bench/twin_studies.py runs/paper /work/paper-2025

Each folder must have been through ``doe run`` (which analyses) and ``doe confirm``. Prints
markdown: the effect estimates with their 95 % t intervals and which are active in each, how
well the estimates and the design points' means agree, the two recommendations, and their
predictions and confirmations.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from scipy import stats


def load(folder: Path) -> dict:
    """A study folder's seed, effects (with t intervals), variance, point means and verdicts."""
    analysis = folder / "analysis"
    spec = yaml.safe_load((folder / "study.yaml").read_text())
    alpha = spec.get("analysis", {}).get("alpha", 0.05)
    effects = pd.read_csv(analysis / "effects.csv").dropna(subset=["effect"]).set_index("term")
    variance = pd.read_csv(analysis / "variance.csv").set_index("component")
    df = int(variance.loc["training seed", "df"])
    half = stats.t.ppf(0.975, df) * 2 * effects.se_coef  # an effect is twice its coefficient
    effects["low"], effects["high"] = effects.effect - half, effects.effect + half
    effects["active"] = effects.p_value < alpha
    results = pd.read_csv(folder / "results.csv")
    factors = [c for c in ("a1", "a2", "a3", "a4", "a5") if c in results]
    response = str(pd.read_csv(analysis / "prediction.csv").response.iloc[0])  # the analysed
    trainings = results.groupby([*factors, "seed"])[response].mean().reset_index()
    points = trainings.groupby(factors)[response].mean()  # over the point's training seeds
    confirm = pd.read_csv(folder / "confirm.csv")
    means = confirm[confirm.row == "mean"].set_index("point")
    means["confirmed"] = means[response]
    return {
        "seed": spec.get("seed"),
        "effects": effects,
        "sd": float(variance.loc["training seed", "std_dev"]),
        "df": df,
        "points": points,
        "recommended": pd.read_csv(analysis / "recommended.csv").set_index("factor"),
        "confirm": means,
        "factors": factors,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("first", type=Path)
    parser.add_argument("second", type=Path)
    args = parser.parse_args()
    a, b = load(args.first), load(args.second)
    name_a, name_b = f"seed {a['seed']}", f"seed {b['seed']}"
    print(
        f"seed-to-seed SD: {name_a} {a['sd']:.1f} ({a['df']} df), {name_b} {b['sd']:.1f} "
        f"({b['df']} df)\n"
    )
    print(f"| term | {name_a}: effect [95 % CI] | {name_b}: effect [95 % CI] | agree |")
    print("|---|---:|---:|---|")
    terms = a["effects"].index.intersection(b["effects"].index)
    order = (a["effects"].loc[terms, "active"] | b["effects"].loc[terms, "active"]).sort_values(
        ascending=False, kind="stable"
    )
    for term in order.index:
        cells = []
        for s in (a, b):
            e = s["effects"].loc[term]
            bold = "**" if e.active else ""
            cells.append(f"{bold}{e.effect:+.1f}{bold} [{e.low:+.1f}, {e.high:+.1f}]")
        ea, eb = a["effects"].loc[term], b["effects"].loc[term]
        agree = (
            "both active"
            if ea.active and eb.active
            else ("one only" if ea.active or eb.active else "neither")
        )
        if ea.active or eb.active:
            print(f"| {term} | {cells[0]} | {cells[1]} | {agree} |")
    inactive = (~(a["effects"].loc[terms, "active"] | b["effects"].loc[terms, "active"])).sum()
    print(f"\n{inactive} more terms active in neither.")
    ea, eb = a["effects"].loc[terms, "effect"], b["effects"].loc[terms, "effect"]
    print(
        f"effect estimates: correlation {np.corrcoef(ea, eb)[0, 1]:.2f} over {len(terms)} "
        f"terms, mean |difference| {np.abs(ea - eb).mean():.1f} points"
    )
    pa, pb = a["points"], b["points"].reindex(a["points"].index)
    diff = (pa - pb).abs()
    print(
        f"design points' means (over their seeds): mean |difference| {diff.mean():.1f}, "
        f"largest {diff.max():.1f} points; correlation {np.corrcoef(pa, pb)[0, 1]:.2f}\n"
    )
    print(f"| | {name_a} | {name_b} |")
    print("|---|---|---|")
    for s_name, key in (("recommended", "value"), ("best observed", "best_observed_value")):
        row = [
            " ".join(f"{f}={s['recommended'].loc[f, key]:g}" for f in a["factors"]) for s in (a, b)
        ]
        print(f"| {s_name} | {row[0]} | {row[1]} |")
        cells = []
        for s in (a, b):
            c = s["confirm"].loc[s_name]
            cells.append(
                f"predicted {c.predicted:.1f}, confirmed **{c.confirmed:.1f}** "
                f"[{c.t_low:.1f}, {c.t_high:.1f}]"
            )
        print(f"| {s_name}: prediction, confirmation | {cells[0]} | {cells[1]} |")


if __name__ == "__main__":
    main()
