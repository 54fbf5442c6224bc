"""The study's baselines beside its agents: DWA and the oracle (``agent.baselines``) and, when the
study's ``nav.planner`` is not ``none``, DWA under that map planner (the navigator variant).

    table = study_baselines(spec, folder)   # baselines.csv: computed once, then read back

Each baseline is evaluated once per study (never per design point) with the study's protocol:
its base config's ``eval`` (test scenario, repeats, episodes, start jitter, LiDAR noise), with
the seed of stream ``StudyStream.BASELINES`` of the study seed, so every baseline meets the same
evaluation worlds. DWA and the oracle run reactive (``nav.planner: none``). The rows, one per
(baseline, repeat) with the columns of eval.csv, go to ``DIR/baselines.csv`` (atomically) with
the hash of the config each was evaluated with; a later report reuses a baseline whose config is
unchanged and evaluates the others again.
"""

from __future__ import annotations

from typing import Any

import pandas as pd

from agent.config import TrainConfig
from agent.evaluate import ProgressFn
from agent.seeding import derive_seed
from doe.design.seeding import StudyStream
from doe.design.spec import StudySpec
from doe.run.folder import StudyFolder
from doe.run.jobs import config_hash, config_json
from navdoe.atomic import write_with

BASELINES_FILE = "baselines.csv"
NAVIGATOR = "DWA + map planner"


def baseline_configs(spec: StudySpec) -> dict[str, tuple[str, TrainConfig]]:
    """Per baseline label: the planner (``agent.baselines.BASELINES``) and the config it is
    evaluated with."""
    base = spec.base_config
    config = base.model_copy(update={"seed": derive_seed(spec.seed, StudyStream.BASELINES)})
    reactive = config.model_copy(update={"nav": config.nav.model_copy(update={"planner": "none"})})
    out = {"DWA": ("dwa", reactive), "oracle": ("oracle", reactive)}
    if base.nav.planner != "none":
        out[NAVIGATOR] = ("dwa", config)
    return out


def study_baselines(spec: StudySpec, folder: StudyFolder,
                    progress: ProgressFn | None = None) -> pd.DataFrame:
    """The baselines' rows of ``folder/baselines.csv``, evaluating (and writing) those missing
    or evaluated with another config; in ``baseline_configs``' order."""
    from agent.baselines import evaluate_baseline

    path = folder.path / BASELINES_FILE
    cached = pd.read_csv(path) if path.is_file() else pd.DataFrame(columns=["baseline", "config"])
    frames, changed = [], False
    for label, (planner, config) in baseline_configs(spec).items():
        digest = config_hash(config_json(config))
        rows = cached[(cached.baseline == label) & (cached.config == digest)]
        if rows.empty:
            step: Any = (None if progress is None else
                         lambda _, done, total, n=label: progress(f"baseline {n}", done, total))
            result = evaluate_baseline(planner, config, progress=step)
            rows = result.repeats.assign(baseline=label, planner=planner, seed=config.seed,
                                         config=digest)
            changed = True
        frames.append(rows)
    table = pd.concat(frames, ignore_index=True)
    columns = ["baseline", "planner", "seed", *[c for c in table.columns if c not in
                                                 ("baseline", "planner", "seed", "config")],
               "config"]
    table = table[columns]
    if changed or len(table) != len(cached):
        write_with(path, lambda p: table.to_csv(p, index=False))
    return table
