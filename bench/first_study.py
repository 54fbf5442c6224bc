"""Candidate designs for studies/first.yaml, each over several study seeds, side by side.

    .venv/bin/python bench/first_study.py --run --out /tmp/first            # every candidate x seed
    .venv/bin/python bench/first_study.py --run --out /tmp/first --only A C --seeds 11
    .venv/bin/python bench/first_study.py --out /tmp/first                  # the table only

A candidate is studies/first.yaml with its design, budget and pack replaced (CANDIDATES). With
--run each candidate x study seed gets its spec OUT/<c>-<seed>.yaml and is run, one after the
other, by `doe run SPEC --out OUT/<c>-<seed> --jobs 2` under /usr/bin/time (OUT/<c>-<seed>.time:
wall and user seconds); a finished folder is reused (doe run resumes). Then, for every folder
that has results.csv and analysis/, it prints a markdown row: the wall time of `doe run` (which
trains, evaluates and analyses), the agents' success rates on `test` (min-max) and their rolling
training success, the active terms with their effects and p-values (and Lenth's ME for an
unreplicated design), the recommended a1..a5, the final model's prediction there and at the
centre (mid-range: every coded factor 0), and whether a3 is found. The figures come from the
folder's analysis/ (effects.csv, recommended.csv, prediction.csv, lenth.csv) except the centre's
prediction, which the analysis does not write: it is the same final model's bounded prediction
(doe.stats.analysis.bounded_predictor) at the centre.

Candidate E (the 8 points of A with 2 training seeds each, 150,000 steps) is studies/first.yaml
since it was measured; its confirmation: `doe confirm OUT/E-11 --jobs 2`.
"""

from __future__ import annotations

import argparse
import copy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

ROOT = Path(__file__).resolve().parents[1]
FIRST = ROOT / "studies" / "first.yaml"
FRACTION_III = {"type": "fractional", "generators": ["D = AB", "E = AC"]}
HALF_V = {"type": "fractional", "resolution": 5}
# name: (design, total_steps, pack, factors kept (None: all), base.reward of the dropped ones)
CANDIDATES: dict[str, tuple[dict, int, int, list[str] | None, dict | None]] = {
    "A": (FRACTION_III, 150_000, 4, None, None),
    "B": ({**FRACTION_III, "replicates": 2}, 75_000, 8, None, None),
    "C": (HALF_V, 75_000, 8, None, None),
    "D": (HALF_V, 150_000, 8, None, None),
    "E": ({**FRACTION_III, "replicates": 2}, 150_000, 8, None, None),
    "F": ({"type": "full", "replicates": 2}, 150_000, 8, ["a1", "a2", "a3"],
          {"a4": 1, "a5": 0.1}),
}


def write_spec(name: str, seed: int, out: Path) -> Path:
    """studies/first.yaml as candidate ``name`` with study seed ``seed``, into OUT."""
    design, steps, pack, keep, fixed = CANDIDATES[name]
    spec = yaml.safe_load(FIRST.read_text("utf-8"))
    spec["seed"] = seed
    spec["design"] = copy.deepcopy(design)
    spec["base"]["train"]["total_steps"] = steps
    spec["run"] = {"pack": pack}
    if keep is not None:
        spec["factors"] = {k: v for k, v in spec["factors"].items() if k in keep}
    if fixed:
        spec["base"].setdefault("reward", {}).update(fixed)
    path = out / f"{name}-{seed}.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False), encoding="utf-8")
    return path


def run(name: str, seed: int, out: Path, jobs: int) -> None:
    spec = write_spec(name, seed, out)
    folder = out / f"{name}-{seed}"
    timing = out / f"{name}-{seed}.time"
    if (folder / "results.csv").is_file() and timing.is_file():
        return
    doe = Path(sys.executable).parent / "doe"
    print(f"doe run {spec} --out {folder} --jobs {jobs}", flush=True)
    with open(out / f"{name}-{seed}.log", "w") as log:
        subprocess.run(["/usr/bin/time", "-o", str(timing), "-f", "%e %U", str(doe), "run",
                        str(spec), "--out", str(folder), "--jobs", str(jobs)],
                       stdout=log, stderr=subprocess.STDOUT, check=True)


def centre_prediction(folder: Path) -> float:
    """The final model's bounded prediction at the centre (coded 0), as analysed by doe run."""
    from doe.run.folder import StudyFolder
    from doe.run.study import analysis_options
    from doe.stats.analysis import analyze, bounded_predictor
    from doe.stats.dataset import load_dataset

    spec, study = StudyFolder.open(folder)
    options = analysis_options(spec)
    data = load_dataset(study.results_file, spec, None, options.response or "success_rate")
    a = analyze(data, options)
    return float(bounded_predictor(data, a.final, options)(np.zeros(len(data.factors)),
                                                           "centre").fit)


def row(folder: Path) -> dict[str, object]:
    spec = yaml.safe_load((folder / "study.yaml").read_text("utf-8"))
    alpha = spec.get("analysis", {}).get("alpha", 0.05)
    analysis = folder / "analysis"
    results = pd.read_csv(folder / "results.csv")
    factors = list(spec["factors"])
    agents = results.groupby([*factors, "seed"]).agg(rate=("success_rate", "mean"),
                                                    train=("train_success_rate", "first"))
    effects = pd.read_csv(analysis / "effects.csv").dropna(subset=["effect"])
    active = effects[effects.p_value < alpha].copy()
    active = active.reindex(active.effect.abs().sort_values(ascending=False).index)
    lenth = analysis / "lenth.csv"
    me = float(pd.read_csv(lenth).me.iloc[0]) if lenth.is_file() else None
    rec = pd.read_csv(analysis / "recommended.csv").set_index("factor")
    pred = pd.read_csv(analysis / "prediction.csv").set_index("point")
    timing = folder.parent / f"{folder.name}.time"
    wall = float(timing.read_text().split()[0]) if timing.is_file() else float("nan")
    a3 = effects.set_index("term").loc["a3"] if "a3" in set(effects.term) else None
    return {
        "study": folder.name,
        "doe run": f"{wall:.0f} s",
        "agents' success %": f"{agents.rate.min():.1f}-{agents.rate.max():.1f}",
        "agents >= 50 %": f"{int((agents.rate >= 50).sum())}/{len(agents)}",
        "train success %": f"{agents.train.min():.0f}-{agents.train.max():.0f}",
        "active terms (effect, p)": "; ".join(f"{r.term} {r.effect:+.1f} (p {r.p_value:.3g})"
                                              for r in active.itertuples()) or "none",
        "Lenth ME": "" if me is None else f"{me:.1f}",
        "a3 effect (p)": "" if a3 is None else f"{a3.effect:+.1f} ({a3.p_value:.3g})",
        "recommended a1..a5": ", ".join(f"{rec.value[f]:g}" if f in rec.index else
                                        f"({spec['base'].get('reward', {}).get(f)})"
                                        for f in ("a1", "a2", "a3", "a4", "a5")),
        "predicted %": f"{pred.fit['recommended']:.1f}",
        "centre %": f"{centre_prediction(folder):.1f}",
        "best observed %": f"{rec.best_observed_mean.iloc[0]:.1f}",
        "a3 found": "yes" if a3 is not None and a3.p_value < alpha else "no",
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("/tmp/first"))
    parser.add_argument("--run", action="store_true", help="run what is missing first")
    parser.add_argument("--only", nargs="+", default=list(CANDIDATES))
    parser.add_argument("--seeds", nargs="+", type=int, default=[11, 12, 13])
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in args.only:
        for seed in args.seeds:
            if args.run:
                run(name, seed, args.out, args.jobs)
            folder = args.out / f"{name}-{seed}"
            if (folder / "analysis" / "recommended.csv").is_file():
                rows.append(row(folder))
    if rows:
        print("| " + " | ".join(rows[0]) + " |")
        print("|" + "---|" * len(rows[0]))
        for r in rows:
            print("| " + " | ".join(str(v) for v in r.values()) + " |")


if __name__ == "__main__":
    main()
